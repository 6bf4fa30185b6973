# ddq_learner_service: the distributed learner's node on the training domain (DDS).
add_library(ddq_learner_service STATIC service.cc flow_control.cc
                                       snapshot_publisher.cc status_report.cc)
target_include_directories(ddq_learner_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_learner_service PUBLIC ddq_learner ddq_dds ddq_report spdlog::spdlog
                      PRIVATE ddq_model_client ddq_io ddq_metrics ddq_flags)

ddq_add_test(learner_service_tests SOURCES flow_control_test.cc LIBS ddq_learner_service)
