# ddq_task: the learning signal's terms and the success test, on positions and observations.
add_library(ddq_task STATIC reward.cc)
target_include_directories(ddq_task PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_task PUBLIC ddq_observation PRIVATE ddq_flags)
