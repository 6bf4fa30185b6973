# twin: the digital twin of the paper's robots (docs/TWIN.md): their wheels and controllers, the
# robots in the Box2D field, and `ddq twin` on the robots' ROS 2 topics. It shares the robot's
# frames with the bridge (ddq_kinematics) and nothing else.

# ddq_twin_control: omni-wheel kinematics, the wheel plant with model error, the factory PID and
# the MEC (paper §5.1-5.2). Pure math: no Box2D, no DDS.
add_library(ddq_twin_control STATIC omni.cc wheel.cc)
target_include_directories(ddq_twin_control PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_twin_control PUBLIC ddq_base ddq_config ddq_kinematics Eigen3::Eigen
                      PRIVATE ddq_flags)
ddq_add_test(twin_control_tests SOURCES twin_control_test.cc LIBS ddq_twin_control)

# ddq_twin: the twin's robots in the Box2D field, and the paper's simulation-vs-robot comparison
# (ddq twin-study).
add_library(ddq_twin STATIC twin_study.cc)
target_include_directories(ddq_twin PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_twin PUBLIC ddq_twin_control ddq_sim ddq_nn PRIVATE ddq_task ddq_flags)
ddq_add_test(twin_study_tests SOURCES twin_study_test.cc LIBS ddq_twin ddq_policy)

# ddq_twin_node: `ddq twin`, the twin robots on the real robots' ROS 2 topics.
add_library(ddq_twin_node STATIC twin_node.cc)
target_include_directories(ddq_twin_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_twin_node PUBLIC ddq_twin_control ddq_sim
                      PRIVATE ddq_ros2_idl ddq_dds spdlog::spdlog ddq_flags)
