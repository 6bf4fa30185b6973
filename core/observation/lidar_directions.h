// The lidar's ray directions: kNumLidarRays unit vectors, evenly spaced from +x
// counter-clockwise (paper Fig. 10). The analytic lidar and the Box2D ray casts share them.
#pragma once

#include <array>

#include "core/base/geometry.h"
#include "core/config/arena_def.h"

namespace ddq {

const std::array<Vec2, kNumLidarRays>& LidarDirections();

}  // namespace ddq
