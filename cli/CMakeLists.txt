# The ddq program (build/bin/ddq): one subcommand per role. It is the only place that includes
# every library; nothing includes it.
add_executable(ddq ddq_main.cc cli.cc signals.cc cmd_arena.cc cmd_render.cc cmd_bench.cc cmd_bench_service.cc
                   cmd_learn.cc cmd_eval.cc cmd_learner.cc cmd_actor.cc cmd_train.cc cmd_export.cc cmd_serve.cc cmd_push_pull.cc cmd_twin.cc cmd_twin_study.cc
                   cmd_bridge.cc cmd_fleet.cc cmd_pki.cc)
target_link_libraries(ddq PRIVATE ddq_bench ddq_launcher ddq_train_supervisor ddq_learner_service ddq_study ddq_actor
                                  ddq_dds ddq_report ddq_onnx ddq_model_server ddq_model_client ddq_io ddq_twin ddq_twin_node
                                  ddq_bridge ddq_fleet ddq_ros2_idl ddq_security ddq_metrics ddq_version ddq_group
                                  CLI11::CLI11 nlohmann_json::nlohmann_json
                                  box2d::box2d ddq_flags)
# Every command file includes CLI11 (Debian 12's 2.1.2, header-only), whose templates cost about
# 6 s a file: in two batches the program builds in 22 s instead of 114 s (docs/BENCHMARKS.md).
# A precompiled header saved a tenth. -DDDQ_UNITY_CLI=OFF (scripts/build with DDQ_UNITY=0)
# builds it one file per unit, which checks each command file's own includes.
option(DDQ_UNITY_CLI "build the ddq program's command files in two unity batches" ON)
if(DDQ_UNITY_CLI)
  set_target_properties(ddq PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 12)
endif()
if(DDQ_SANITIZE)
  target_sources(ddq PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer_options.cc)
endif()
if(BUILD_TESTING)
  add_dependencies(train_supervisor_tests ddq)  # its whole-run test starts the ddq binary
endif()
