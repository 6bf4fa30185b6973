# ddq_bench: the ddq bench figures, each a function from options to one JSON object: the arena
# and the learner on one core, the distributed service's ingest, broadcast and train runs, and
# the model server's downloads.
# The service bench starts `ddq train` as /proc/self/exe, so it runs only inside ddq.
add_library(ddq_bench STATIC bench_util.cc arena_bench.cc learner_bench.cc ingest_bench.cc
                             broadcast_bench.cc service_bench.cc serve_bench.cc
                             bridge_bench.cc learner_group_bench.cc)
target_include_directories(ddq_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_bench PUBLIC ddq_config nlohmann_json::nlohmann_json
                      PRIVATE ddq_learner_service ddq_learner ddq_dds ddq_sim ddq_nn ddq_launcher
                              ddq_model_server ddq_policy ddq_io ddq_bridge ddq_ros2_idl ddq_security ddq_group
                              PkgConfig::HTTPLIB
                              box2d::box2d spdlog::spdlog ddq_flags)
