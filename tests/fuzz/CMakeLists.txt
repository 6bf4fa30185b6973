# libFuzzer targets (docs/FUZZING.md), built only with DDQ_FUZZ (clang): every library is then
# instrumented with -fsanitize=fuzzer-no-link,address,undefined (top-level CMakeLists.txt) and
# these binaries link libFuzzer's main with -fsanitize=fuzzer. `scripts/build fuzz` builds the
# `ddq_fuzz` target into build-asan/; `scripts/fuzz` runs them.

# ddq_add_fuzzer(name SOURCE file LIBS ...): one libFuzzer binary in build-asan/fuzz/.
function(ddq_add_fuzzer name)
  cmake_parse_arguments(F "" "SOURCE" "LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCE})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${F_LIBS} spdlog::spdlog protobuf::libprotobuf ddq_flags)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  set(DDQ_FUZZERS ${DDQ_FUZZERS} ${name} PARENT_SCOPE)
endfunction()

set(DDQ_FUZZERS)
ddq_add_fuzzer(fuzz_cdr SOURCE cdr_fuzz.cc
               LIBS ddq_dds ddq_idl ddq_ros2_idl ddq_bridge ddq_bridge_core ddq_policy)
ddq_add_fuzzer(fuzz_snapshot SOURCE snapshot_fuzz.cc LIBS ddq_policy ddq_io)
ddq_add_fuzzer(fuzz_checkpoint SOURCE checkpoint_fuzz.cc LIBS ddq_learner ddq_io)
ddq_add_fuzzer(fuzz_yaml SOURCE yaml_fuzz.cc LIBS ddq_sim ddq_config)
ddq_add_fuzzer(fuzz_http SOURCE http_fuzz.cc LIBS ddq_model_server ddq_policy)

# The seed generator: an ordinary program (same instrumentation, no libFuzzer main).
add_executable(fuzz_make_corpus make_corpus.cc)
target_include_directories(fuzz_make_corpus PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(fuzz_make_corpus PRIVATE DDQ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(fuzz_make_corpus PRIVATE ddq_dds ddq_idl ddq_ros2_idl ddq_policy ddq_io
                      ddq_learner ddq_sim ddq_flags)
set_target_properties(fuzz_make_corpus PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                  ${CMAKE_BINARY_DIR}/fuzz)

add_custom_target(ddq_fuzz DEPENDS ${DDQ_FUZZERS} fuzz_make_corpus)
