# ddq_config: the definition structs, the schema, YAML and --set. At the bottom: it includes no
# simulation, network or DDS code.
add_library(ddq_config STATIC config.cc run_config.cc arena_def.cc learner_def.cc service_def.cc
                              host_address.cc)
target_include_directories(ddq_config PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/ddq>)
target_link_libraries(ddq_config PUBLIC yaml-cpp PRIVATE ddq_flags)
ddq_add_test(config_tests SOURCES config_test.cc service_def_test.cc host_address_test.cc
             LIBS ddq_config)
