# bridge: the digital twin's robot model (twin/) and, later, the bridge to the robots' ROS 2 Pis.

# ddq_twin_control: omni-wheel kinematics, the wheel plant with model error, the factory PID and
# the MEC (paper §5.1-5.2). Pure math: no Box2D, no DDS.
add_library(ddq_twin_control STATIC twin/omni.cc twin/wheel.cc)
target_include_directories(ddq_twin_control PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_twin_control PUBLIC ddq_base ddq_config Eigen3::Eigen PRIVATE ddq_flags)
ddq_add_test(twin_control_tests SOURCES twin/twin_control_test.cc LIBS ddq_twin_control)

# ddq_twin: the twin's robots in the Box2D field, and the paper's simulation-vs-robot comparison
# (ddq twin-study).
add_library(ddq_twin STATIC twin/twin_study.cc)
target_include_directories(ddq_twin PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_twin PUBLIC ddq_twin_control ddq_sim ddq_nn PRIVATE ddq_task ddq_flags)

# ddq_twin_node: `ddq twin`, the twin robots on the real robots' ROS 2 topics.
add_library(ddq_twin_node STATIC twin/twin_node.cc)
target_include_directories(ddq_twin_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_twin_node PUBLIC ddq_twin_control ddq_sim
                      PRIVATE ddq_ros2_idl ddq_dds spdlog::spdlog ddq_flags)

# ddq_bridge_core: the bridge's logic without DDS: the team pilot (decisions and the arena's
# velocity model at the command rate), the safety filter, and the fleet's state machine (what
# each robot is sent, and why; docs/BRIDGE.md). No Box2D.
add_library(ddq_bridge_core STATIC bridge_core.cc fleet_control.cc)
target_include_directories(ddq_bridge_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_bridge_core PUBLIC ddq_twin_control ddq_observation ddq_policy ddq_nn
                      PRIVATE spdlog::spdlog ddq_flags)

# ddq_bridge: `ddq bridge` on the robots' ROS 2 topics, and where its policy comes from (a file,
# the model server, the training domain's weights).
add_library(ddq_bridge STATIC bridge_node.cc policy_feed.cc ros2_inputs.cc)
target_include_directories(ddq_bridge PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_bridge PUBLIC ddq_bridge_core ddq_config
                      PRIVATE ddq_ros2_idl ddq_dds ddq_model_client spdlog::spdlog ddq_flags)

# The bridge's logic, and its model server feed against a server each test scripts (the feed
# is in ddq_bridge, so this binary links DDS, though no test here starts a participant).
ddq_add_test(bridge_core_tests SOURCES bridge_core_test.cc fleet_control_test.cc policy_feed_test.cc
             LIBS ddq_bridge_core ddq_bridge ddq_sim ddq_io ddq_proto PkgConfig::HTTPLIB
                  spdlog::spdlog nlohmann_json::nlohmann_json)
