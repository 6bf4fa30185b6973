# End-to-end tests: the wire generators and every ddq command, run as real processes.
ddq_add_test(wire_tests SOURCES wire_test.cc LIBS ddq_idl ddq_proto)
ddq_add_test(cli_tests SOURCES cli_test.cc LIBS nlohmann_json::nlohmann_json)
add_dependencies(cli_tests ddq)
ddq_add_test(service_tests SOURCES service_test.cc LIBS ddq_learner_service ddq_actor)
ddq_add_test(fault_tests SOURCES fault_test.cc LIBS ddq_dds nlohmann_json::nlohmann_json)
add_dependencies(fault_tests ddq)
ddq_add_test(train_tests SOURCES train_test.cc LIBS nlohmann_json::nlohmann_json)
add_dependencies(train_tests ddq)
