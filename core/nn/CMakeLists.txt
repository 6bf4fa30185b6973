# ddq_nn: Eigen float MLPs (layers, losses), the Adam optimiser and the GEMM yardstick.
add_library(ddq_nn STATIC nn.cc adam.cc gemm.cc)
target_include_directories(ddq_nn PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/ddq>)
target_link_libraries(ddq_nn PUBLIC ddq_base Eigen3::Eigen ddq_arch PRIVATE ddq_flags)
ddq_add_test(nn_tests SOURCES nn_test.cc adam_test.cc LIBS ddq_nn)
