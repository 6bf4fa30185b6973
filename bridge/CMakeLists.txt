# bridge: `ddq bridge`, trained policies driving the robots' ROS 2 Pis behind a safety layer.

# ddq_bridge_core: the bridge's logic without DDS: the team pilot (decisions and the arena's
# velocity model at the command rate), the safety filter, and the fleet's state machine (what
# each robot is sent, and why; docs/BRIDGE.md). No Box2D.
add_library(ddq_bridge_core STATIC bridge_core.cc fleet_control.cc)
target_include_directories(ddq_bridge_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_bridge_core PUBLIC ddq_kinematics ddq_observation ddq_policy ddq_nn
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
