// A simulator layout (core/sim/layout.h) as the bridge's FieldLayout: for `ddq bridge --layout`,
// the benchmark and tests. The caller links ddq_sim; the bridge's own libraries do not.
#pragma once

#include "bridge/bridge_core.h"
#include "core/sim/layout.h"

namespace ddq {

inline FieldLayout FieldLayoutOf(const ArenaDef& def, const Layout& l) {
  FieldLayout f;
  f.width = def.field_width;
  f.height = def.field_height;
  f.rects = StaticRects(l);
  f.targets = l.targets;
  return f;
}

}  // namespace ddq
