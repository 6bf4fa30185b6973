#include "core/config/arena_def.h"

#include <cmath>
#include <sstream>

namespace ddq {

const char* Name(LidarMethod m) { return m == LidarMethod::kBox2d ? "box2d" : "analytic"; }
const char* Name(TargetOrder o) { return o == TargetOrder::kIndex ? "index" : "assigned"; }

ArenaDef DefaultArenaDef() { return ArenaDef{}; }

void ValidateArenaDef(const ArenaDef& d) {
  auto fail = [](const std::string& msg) { throw ConfigError(msg); };
  if (d.min_box_distance > d.max_box_distance)
    fail("config key 'arena.min_box_distance' must not exceed 'arena.max_box_distance'");
  // Two robots closing at top speed move 2 * max_speed * dt per substep. Box2D sees the
  // overlap only if that is below the sum of their radii's span (2 diameters); keep it below
  // one diameter so every approach has at least two overlapping samples.
  const double closing = 2.0 * d.max_speed * d.SubstepDt();
  if (closing >= d.robot_diameter) {
    std::ostringstream os;
    os << "config key 'arena.substeps': " << d.substeps << " substeps let two robots at "
       << "arena.max_speed close " << closing << " m per substep, which is not below "
       << "arena.robot_diameter (" << d.robot_diameter << " m); they could tunnel. Use at least "
       << static_cast<int>(std::floor(2.0 * d.max_speed * d.decision_dt / d.robot_diameter)) + 1
       << " substeps";
    fail(os.str());
  }
  auto range = [&](double lo, double hi, const char* a, const char* b) {
    if (lo > hi)
      fail(std::string("config key 'arena.") + a + "' must not exceed 'arena." + b + "'");
  };
  range(d.door_width_min, d.door_width_max, "door_width_min", "door_width_max");
  range(d.blocks_min, d.blocks_max, "blocks_min", "blocks_max");
  range(d.block_length_min, d.block_length_max, "block_length_min", "block_length_max");
  range(d.block_width_min, d.block_width_max, "block_width_min", "block_width_max");
  if (d.family_gate + d.family_wall + d.family_blocks + d.family_none <= 0)
    fail(
        "config keys 'arena.family_gate', 'arena.family_wall', 'arena.family_blocks' and "
        "'arena.family_none': at least one obstacle family needs a weight above 0");
  const double longest = std::max({d.box_small_length, d.box_medium_length, d.box_big_length});
  if (longest + 2 * d.layout_clearance >= std::min(d.field_width, d.field_height))
    fail(
        "config key 'arena.field_width'/'arena.field_height': the field is too small for the "
        "boxes at 'arena.layout_clearance'");
}

}  // namespace ddq
