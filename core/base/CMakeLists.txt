# ddq_base: plane geometry, the least-cost assignment, seeded RNG streams and a deterministic
# thread pool. Header-mostly; no simulation.
add_library(ddq_base STATIC geometry.cc parallel.cc)
target_include_directories(ddq_base PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/ddq>)
target_link_libraries(ddq_base PUBLIC ddq_config Threads::Threads PRIVATE ddq_flags)
ddq_add_test(base_tests SOURCES geometry_test.cc LIBS ddq_base)
