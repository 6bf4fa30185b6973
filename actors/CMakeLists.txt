# ddq_actor: the environment actor (DESIGN §2). Depends on core only, never on learner/.
add_library(ddq_actor STATIC actor.cc)
target_include_directories(ddq_actor PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_actor PUBLIC ddq_dds PRIVATE ddq_flags)
