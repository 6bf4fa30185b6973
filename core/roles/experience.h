// What flows between the roles (docs/ARCHITECTURE.md), independent of transport: a batch of real
// transitions as an actor hands it on, and one finished episode's report. The DDS codecs
// (core/dds/codec.h) turn them into wire types and back.
#pragma once

#include <cstdint>
#include <vector>

#include "core/config/arena_def.h"
#include "core/observation/observation.h"
#include "core/task/episode.h"

namespace ddq {

struct ExperienceBatch {
  uint32_t actor_id = 0;
  uint64_t sequence = 0;               // per actor, from 0; a gap is a batch that never arrived
  uint64_t policy_version = 0;         // of the weights the actor acted with (one per batch)
  std::vector<float> obs;              // count x kObsDim
  std::vector<float> next_obs;         // count x kObsDim
  std::vector<int32_t> action;         // count
  std::vector<float> reward;           // count: the learning signal
  std::vector<uint8_t> terminal;       // count; 0: episodes end by the time limit, so bootstrap
  std::vector<StaticRectSet> layouts;  // each episode's static rectangles, once per batch
  std::vector<uint16_t> layout;        // count: each transition's entry in `layouts`

  uint32_t count() const { return uint32_t(action.size()); }
  // Empties the batch; the vectors keep their capacity.
  void Clear() {
    obs.clear(), next_obs.clear(), action.clear(), reward.clear(), terminal.clear();
    layouts.clear(), layout.clear();
  }
};

struct EpisodeReport {
  uint32_t actor_id = 0;
  uint32_t arena_id = 0;
  uint64_t episode = 0;  // the actor's own count, from 1
  uint64_t policy_version = 0;
  double epsilon = 0;
  EpisodeStats stats;
};

}  // namespace ddq
