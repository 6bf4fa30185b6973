# ddq_kinematics: a planar robot's twist and its frames (body <-> world, yaw <-> quaternion),
# which the bridge and the twin share. Pure math.
add_library(ddq_kinematics STATIC frames.cc)
target_include_directories(ddq_kinematics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_kinematics PRIVATE ddq_flags)
ddq_add_test(kinematics_tests SOURCES frames_test.cc LIBS ddq_kinematics)
