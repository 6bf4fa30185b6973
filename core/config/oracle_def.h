// OracleDef: the scripted oracle's settings (core/sim/oracle.h), YAML section `oracle`.
#pragma once

#include "core/config/config.h"

namespace ddq {

struct OracleDef {
  double grid_cell = 0.03;     // metres per cell of the planning grid
  double clearance = 0.04;     // metres kept between a robot's edge and static bodies
  double lookahead = 0.25;     // metres along the path to aim at
  double braking = 0.2;        // metres/second^2 assumed for stopping (below acceleration: lag)
  double avoid_radius = 0.22;  // metres; closer robots repel each other
  double approach_gain = 1.0;  // fraction of the remaining distance to cover per decision
};
void VisitOracleDef(OracleDef& def, FieldVisitor& v);

}  // namespace ddq
