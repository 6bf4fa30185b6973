# model_server (docs/MODEL_SERVER.md): the snapshot store, its HTTP server and client, and the
# ONNX export of a policy (onnx/). The store and the client link neither Box2D nor the learner.
add_subdirectory(onnx)

# ddq_model_store: content-addressed snapshot files with an atomic index and retention.
add_library(ddq_model_store STATIC store.cc)
target_include_directories(ddq_model_store PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_model_store PUBLIC ddq_task nlohmann_json::nlohmann_json
                      PRIVATE ddq_policy ddq_io spdlog::spdlog ddq_flags)

# ddq_model_client: push, fetch and verified, resumable pulls over HTTP(S).
add_library(ddq_model_client STATIC client.cc)
target_include_directories(ddq_model_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_model_client PUBLIC nlohmann_json::nlohmann_json
                      PRIVATE ddq_policy ddq_io PkgConfig::HTTPLIB ddq_flags)

# ddq_model_server: the store over HTTP(S), on cpp-httplib.
add_library(ddq_model_server STATIC server.cc front_door.cc)
target_include_directories(ddq_model_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_model_server PUBLIC ddq_model_store
                      PRIVATE ddq_onnx ddq_policy ddq_io ddq_config PkgConfig::HTTPLIB
                              OpenSSL::SSL OpenSSL::Crypto spdlog::spdlog ddq_flags)

ddq_add_test(model_store_tests SOURCES store_test.cc LIBS ddq_model_store ddq_io ddq_proto)
# The server without a socket, and the client's pulls against a server each test scripts.
ddq_add_test(model_server_unit_tests SOURCES server_test.cc client_test.cc
             LIBS ddq_model_server ddq_model_client ddq_io ddq_proto ddq_security PkgConfig::HTTPLIB
                  OpenSSL::SSL)
