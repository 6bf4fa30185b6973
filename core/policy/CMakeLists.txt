# ddq_policy: a snapshot -> a greedy (or epsilon-greedy) action. No Box2D, no learner code.
add_library(ddq_policy STATIC q_policy.cc policy.cc)
target_include_directories(ddq_policy PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/ddq>)
target_link_libraries(ddq_policy PUBLIC ddq_io ddq_observation ddq_config PRIVATE ddq_flags)
