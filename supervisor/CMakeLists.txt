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
                      PRIVATE ddq_launcher ddq_dds ddq_security ddq_learner_service ddq_metrics ddq_io
                              spdlog::spdlog ddq_flags)
ddq_add_test(train_supervisor_tests SOURCES train_supervisor_test.cc LIBS ddq_train_supervisor
             ddq_security)
