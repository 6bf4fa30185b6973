// The bridge's checks on what the robots' domain sends it (docs/BRIDGE.md): a layout message
// and a camera pose are data from the network, validated before the pilot sees them. Pure
// functions over the generated ROS 2 types, so the fuzz targets (tests/fuzz) run them too.
#pragma once

#include <string>

#include "Layout.h"
#include "PoseStamped.h"
#include "bridge/bridge_core.h"

namespace ddq {

// A layout message as a FieldLayout; "" when valid (a positive finite field size, finite
// rectangles of positive size, targets inside the field), else why not. `out` is untouched
// unless valid.
std::string LayoutFromMessage(const ddq_msgs::msg::Layout& m, FieldLayout* out);

// A camera pose as a RobotPose, for a field of `width` x `height` metres; false (and `out`
// untouched) for a non-finite position, a quaternion whose norm is not within 0.1 of 1, or a
// position more than a metre outside the field.
bool PoseFromMessage(const geometry_msgs::msg::PoseStamped& p, double width, double height,
                     RobotPose* out);

}  // namespace ddq
