# ddq_observation: the 30-float observation, the virtual lidar against rectangles and the action
# model, as pure functions. It must not link Box2D (tests/deps checks it).
add_library(ddq_observation STATIC observation.cc actions.cc)
target_include_directories(ddq_observation PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/ddq>)
target_link_libraries(ddq_observation PUBLIC ddq_base PRIVATE ddq_flags)
ddq_add_test(observation_tests SOURCES observation_test.cc LIBS ddq_observation)
