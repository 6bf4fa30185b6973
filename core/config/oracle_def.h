// OracleDef: the scripted oracle's settings (core/sim/oracle.h), YAML section `oracle`.
#pragma once

#include "core/config/config.h"

namespace ddq {

struct OracleDef {
  double grid_cell = 0.03;
  double clearance = 0.04;
  double lookahead = 0.25;
  double braking = 0.2;
  double avoid_radius = 0.22;
  double approach_gain = 1.0;
};

// The fields' units, ranges and meanings, written once: YAML keys, --set, range checks, the
// resolved-config dump and `ddq config --doc` all come from here.
inline void VisitOracleDef(OracleDef& d, FieldVisitor& v) {
  v.Field("grid_cell", d.grid_cell, 0.005, 0.5, "metres per cell of the oracle's planning grid");
  v.Field("clearance", d.clearance, 0.0, 0.5, "metres between a robot's edge and static bodies");
  v.Field("lookahead", d.lookahead, 0.01, 5.0, "metres along the planned path to aim at");
  v.Field("braking", d.braking, 0.01, 50.0,
          "metres/second^2 assumed when slowing for a target (below acceleration: one decision "
          "of lag)");
  v.Field("approach_gain", d.approach_gain, 0.05, 2.0,
          "fraction of the remaining distance to cover in one decision");
  v.Field("avoid_radius", d.avoid_radius, 0.0, 5.0, "metres; closer robots repel each other");
}

}  // namespace ddq
