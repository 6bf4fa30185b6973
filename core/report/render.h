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

// One run of an episode, named in the legend.
struct LabelledTrajectory {
  std::string label;
  std::vector<std::array<Vec2, kNumRobots>> trajectory;
};
// Several runs of one episode in one picture (e.g. the simulation and the twin with and without
// the MEC, as in the paper's Figs 25-29): each in the robots' colours, the first solid, the
// second dashed, the rest dotted; the heading names them.
void RenderRunsPng(const ArenaDef& def, const Layout& layout,
                   const std::vector<LabelledTrajectory>& runs, const std::string& path,
                   const RenderDef& render = {});

}  // namespace ddq
