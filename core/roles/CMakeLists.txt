# ddq_roles: the role interfaces (WeightSource, ExperienceSink, ExperienceSource,
# WeightPublisher), the types that flow between them, and their in-process implementations.
add_library(ddq_roles STATIC in_process.cc)
target_include_directories(ddq_roles PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_roles PUBLIC ddq_nn ddq_observation PRIVATE ddq_flags)
ddq_add_test(roles_tests SOURCES in_process_test.cc LIBS ddq_roles)
