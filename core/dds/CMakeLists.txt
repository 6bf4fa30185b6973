# ddq_dds: participants and profiles (local stays on the host), the training topics' QoS,
# sample validation, and the codecs between the role types and the wire types.
add_library(ddq_dds STATIC dds.cc wire_check.cc codec.cc pinning.cc roles_dds.cc)
target_include_directories(ddq_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_dds PUBLIC ddq_roles ddq_io ddq_nn ddq_config ddq_idl fastrtps fastcdr
                      spdlog::spdlog
                      PRIVATE ddq_security ddq_flags)
ddq_add_test(dds_tests SOURCES wire_check_test.cc pinning_test.cc LIBS ddq_dds)
