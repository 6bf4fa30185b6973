# ddq_launcher: child processes of the ddq program itself, started and stopped as a group (the
# train launcher's learner and actors, the service bench's `ddq train`).
add_library(ddq_launcher STATIC launcher.cc)
target_include_directories(ddq_launcher PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_launcher PRIVATE spdlog::spdlog ddq_flags)

# ddq_train_supervisor: `ddq train`'s supervisor, the learner, the run's model server and the
# actors as children, watched until the run ends (train_supervisor.h).
add_library(ddq_train_supervisor STATIC train_supervisor.cc)
target_include_directories(ddq_train_supervisor PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_train_supervisor PUBLIC ddq_config ddq_idl nlohmann_json::nlohmann_json
                      PRIVATE ddq_launcher ddq_dds ddq_learner_service ddq_metrics ddq_io
                              spdlog::spdlog ddq_flags)
ddq_add_test(train_supervisor_tests SOURCES train_supervisor_test.cc LIBS ddq_train_supervisor)

add_subdirectory(bench)

# The ddq program (build/bin/ddq): one subcommand per role. It is the only place that includes
# every library; nothing includes it.
add_executable(ddq ddq_main.cc cli.cc signals.cc cmd_arena.cc cmd_bench.cc cmd_bench_service.cc
                   cmd_learn.cc cmd_service.cc cmd_export.cc cmd_model_server.cc cmd_twin.cc
                   cmd_bridge.cc cmd_fleet.cc cmd_pki.cc)
target_link_libraries(ddq PRIVATE ddq_bench ddq_launcher ddq_train_supervisor ddq_learner_service ddq_study ddq_actor
                                  ddq_dds ddq_report ddq_onnx ddq_model_server ddq_model_client ddq_io ddq_twin ddq_twin_node
                                  ddq_bridge ddq_fleet ddq_ros2_idl ddq_security ddq_metrics ddq_version
                                  CLI11::CLI11 nlohmann_json::nlohmann_json
                                  box2d::box2d ddq_flags)
if(DDQ_SANITIZE)
  target_sources(ddq PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer_options.cc)
endif()
if(BUILD_TESTING)
  add_dependencies(train_supervisor_tests ddq)  # its whole-run test starts the ddq binary
endif()
