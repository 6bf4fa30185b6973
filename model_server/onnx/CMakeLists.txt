# ddq_onnx: a policy's Q-network as an ONNX model (`ddq export`, the model server's /onnx).
# Its own minimal ONNX schema (ddq_onnx.proto) is compiled by protoc at build time. It links the
# policy and io libraries only: no Box2D, no learner or DDS code.
add_library(ddq_onnx_proto STATIC ddq_onnx.proto)
protobuf_generate(TARGET ddq_onnx_proto LANGUAGE cpp
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/proto)
target_include_directories(ddq_onnx_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/proto)
target_link_libraries(ddq_onnx_proto PUBLIC protobuf::libprotobuf)
# Generated code is not ours to fix; keep it out of the warning gate.
target_compile_options(ddq_onnx_proto PRIVATE -w)

add_library(ddq_onnx STATIC onnx_export.cc)
target_include_directories(ddq_onnx PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/proto)
target_link_libraries(ddq_onnx PUBLIC ddq_policy ddq_io ddq_onnx_proto protobuf::libprotobuf
                                      nlohmann_json::nlohmann_json
                               PRIVATE ddq_observation ddq_task ddq_flags)
target_compile_definitions(ddq_onnx PRIVATE DDQ_PROJECT_VERSION="${PROJECT_VERSION}")

# Runs the exported model in onnxruntime (node, tests/onnx) and the ONNX checker (python3-onnx);
# both come from scripts/setup.
ddq_add_test(onnx_export_test SOURCES onnx_export_test.cc
             LIBS ddq_onnx ddq_policy ddq_observation ddq_io nlohmann_json::nlohmann_json)
