# ddq_acting: the one acting loop (Actor) over the role interfaces; no DDS, no learner code.
add_library(ddq_acting STATIC actor.cc)
target_include_directories(ddq_acting PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_acting PUBLIC ddq_sim ddq_roles ddq_policy ddq_config spdlog::spdlog
                      PRIVATE ddq_flags)

# ddq_actor: the actor process's node: the acting loop on the training domain's topics.
# Its process around it (actor_node.h): the metrics page and the progress log.
add_library(ddq_actor STATIC dds_actor.cc actor_node.cc)
target_include_directories(ddq_actor PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_actor PUBLIC ddq_acting ddq_dds PRIVATE ddq_metrics spdlog::spdlog
                      ddq_flags)
