# ddq_task: the learning signal's terms and the success test, on positions and observations, and
# the evaluation metrics with their ranking rule.
add_library(ddq_task STATIC reward.cc metrics.cc)
target_include_directories(ddq_task PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_task PUBLIC ddq_observation ddq_proto PRIVATE ddq_flags)
