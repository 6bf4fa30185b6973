// Layouts from files (docs/ARENA.md, "Layout files"): fixed fields, such as the real one as the
// ceiling camera measured it, for `ddq eval | render | oracle | twin-study --layout FILE`.
//
//   boxes:      # exactly two: the first is where the robots start, the second where they re-form
//     - {size: [0.87, 0.575], center: [0.95, 2.00], angle_deg: 15}
//     - {size: [0.58, 0.43], center: [3.10, 1.20], angle_deg: -30}
//   obstacles:  # 0 to kMaxObstacles (6); optional, none when left out
//     - {size: [0.30, 0.15], center: [1.90, 1.05], angle_deg: 90}
//     - {size: [0.30, 0.15], center: [2.10, 2.10], angle_deg: 90}
//   starts:  [[x, y], [x, y], [x, y]]   # optional: default, the first box's grasp points
//   targets: [[x, y], [x, y], [x, y]]   # optional: default, the second box's grasp points
//
// Metres from the field's lower-left corner; angles in degrees; size is [length, width], length
// along the body's x axis at angle 0. A file holds one layout, or a map from names to layouts.
#pragma once

#include <string>
#include <vector>

#include "core/config/arena_def.h"
#include "core/sim/layout.h"

namespace ddq {

struct NamedLayout {
  std::string name;  // the map key, or the file's stem for a single layout
  Layout layout;
};

// Every layout in the file, in file order, each checked with CheckLayout. Throws ConfigError
// naming the file, the layout and the reason: a missing or malformed field, more obstacles than a
// layout holds, a body outside the field, overlapping bodies, a start or target inside a body, or a
// target unreachable from its start.
std::vector<NamedLayout> LoadLayouts(const ArenaDef& def, const std::string& path);
// The same from YAML text, named `origin` in errors.
std::vector<NamedLayout> ParseLayouts(const ArenaDef& def, const std::string& yaml,
                                      const std::string& origin, const std::string& single_name);

// `layout` with each start moved by up to arena.start_noise (uniform on the disc, as
// GenerateLayout does), drawn from `seed`; redrawn (at most 100 times) while the result fails
// CheckLayout, and the given starts when no draw passes. A pure function of its arguments.
// The layout named `name` of a file's (`origin`, for the message), or its first when `name` is
// empty. Throws ConfigError listing the names the file has.
const NamedLayout& FindLayout(const std::vector<NamedLayout>& layouts, const std::string& name,
                              const std::string& origin);

Layout JitterStarts(const ArenaDef& def, const Layout& layout, uint64_t seed);

}  // namespace ddq
