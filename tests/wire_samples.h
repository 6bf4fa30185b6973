// Well-formed training samples for the tests that play a peer on the domain (a rogue writer, an
// intruder): they pass every check of core/dds/wire_check.h, so only whom they claim to be from
// decides their fate.
#pragma once

#include <cstdint>
#include <string>

#include "core/config/arena_def.h"
#include "core/dds/wire_check.h"
#include "trainingPubSubTypes.h"

namespace ddq::testing {

// Two transitions (actions 1 and 2, reward 0, not terminal) of run `run_id`, actor `actor_id`.
inline wire::TransitionBatch TwoTransitions(const std::string& run_id, uint32_t actor_id) {
  wire::TransitionBatch b;
  b.run_id(run_id);
  b.actor_id(actor_id);
  b.count(2);
  b.obs().assign(2 * kObsDim, 0.1f);
  b.next_obs().assign(2 * kObsDim, 0.1f);
  b.action() = {1, 2};
  b.reward() = {0, 0};
  b.terminal() = {0, 0};
  b.layout() = {0, 0};
  b.rects().assign(size_t(kNumBoxes + kMaxObstacles) * kRectFloats, 0.2f);
  return b;
}

}  // namespace ddq::testing
