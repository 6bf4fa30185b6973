# ddq_io: snapshot and checkpoint files (the verified envelope, SHA-256 by libcrypto) and
# networks <-> snapshot tensors.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
add_library(ddq_io STATIC files.cc sha256.cc snapshot_io.cc nn_snapshot.cc)
target_include_directories(ddq_io PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/ddq>)
target_link_libraries(ddq_io PUBLIC ddq_nn ddq_proto PRIVATE OpenSSL::Crypto ddq_flags)
ddq_add_test(io_tests SOURCES sha256_test.cc snapshot_io_test.cc LIBS ddq_io)
