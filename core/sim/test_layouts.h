// Hand-made layouts for tests: bodies where a test can compute the answers by hand.
#pragma once

#include "core/sim/layout.h"

namespace ddq::testing {

// One small box at (2.0, 1.5) with angle `box_angle`, the second box and both obstacles
// parked in the corners, robots at `starts`, targets near the top-right corner box.
inline Layout OpenLayout(std::array<Vec2, kNumRobots> starts, float box_angle = 0) {
  Layout l;
  l.boxes[0] = {{2.0f, 1.5f}, {0.29f, 0.215f}, box_angle};
  l.boxes[1] = {{3.6f, 2.7f}, {0.2f, 0.1f}, 0};
  l.obstacles[0] = {{0.25f, 0.2f}, {0.1f, 0.05f}, 0};
  l.obstacles[1] = {{3.75f, 0.2f}, {0.1f, 0.05f}, 0};
  l.box_size = {0, 0};
  l.starts = starts;
  l.targets = {Vec2{3.3f, 2.4f}, Vec2{3.5f, 2.4f}, Vec2{3.7f, 2.4f}};
  return l;
}

}  // namespace ddq::testing
