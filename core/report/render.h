// Pictures of an episode as in the paper's Fig. 14-20: the field, boxes, obstacles, squares at
// the robots' starts, numbered circles at the targets, and each robot's trajectory.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/config/arena_def.h"
#include "core/sim/layout.h"

namespace ddq {

struct RenderDef {
  int pixels_per_metre = 200;
  std::string title;  // drawn at the top when non-empty
};

// Writes a PNG to `path`; throws std::runtime_error naming the path when it cannot.
void RenderEpisodePng(const ArenaDef& def, const Layout& layout,
                      const std::vector<std::array<Vec2, kNumRobots>>& trajectory,
                      const std::string& path, const RenderDef& render = {});

}  // namespace ddq
