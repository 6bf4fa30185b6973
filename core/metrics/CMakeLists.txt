# ddq_metrics: a process's live metrics as a Prometheus text page on loopback, and the run
# folder's endpoints.json that lists every such page (docs/OPERATIONS.md).
add_library(ddq_metrics STATIC metrics.cc)
target_include_directories(ddq_metrics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_metrics PUBLIC ddq_config PRIVATE ddq_io PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                                          spdlog::spdlog Threads::Threads ddq_flags)
ddq_add_test(metrics_tests SOURCES metrics_test.cc LIBS ddq_metrics PkgConfig::HTTPLIB
             nlohmann_json::nlohmann_json)
