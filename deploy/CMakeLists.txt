# The ddq program (build/bin/ddq): one subcommand per role. It is the only place that includes
# every library; nothing includes it.
add_executable(ddq ddq_main.cc cli.cc signals.cc cmd_arena.cc cmd_bench.cc cmd_bench_service.cc cmd_learn.cc cmd_service.cc process.cc)
target_link_libraries(ddq PRIVATE ddq_learner_service ddq_study ddq_actor ddq_dds ddq_report CLI11::CLI11
                                  nlohmann_json::nlohmann_json
                                  box2d::box2d ddq_flags)
if(DDQ_SANITIZE)
  target_sources(ddq PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer_options.cc)
endif()
