// M arenas side by side, stepped together (as an actor process runs them). Arena i's episode e
// uses the layout seed MixSeed(seed, i, e), so every episode is reproducible on its own and the
// result is identical at any thread count.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/base/parallel.h"
#include "core/sim/arena.h"

namespace ddq {

struct VecStep {
  std::vector<float> next_obs;         // M x kNumRobots x kObsDim, after the step, before any reset
  std::vector<float> reward;           // M x kNumRobots
  std::vector<uint8_t> done;           // M; the arena was reset after its final step
  std::vector<EpisodeStats> finished;  // stats of the episodes that ended in this step
};

class VecArena {
 public:
  VecArena(const ArenaDef& def, int num_arenas, uint64_t seed, int threads = 1);

  int size() const { return int(arenas_.size()); }
  // Current observations, M x kNumRobots x kObsDim (after resets).
  const std::vector<float>& observations() const { return obs_; }
  // actions: M x kNumRobots. Ended arenas are reset to their next episode.
  void Step(const int* actions, VecStep* out);
  Arena& arena(int i) { return arenas_[i]; }
  const Arena& arena(int i) const { return arenas_[i]; }
  uint64_t episodes_started(int i) const { return episode_[i]; }
  // Resets arena i to the start of its episode episodes[i] (checkpoint restore).
  void RestoreEpisodes(const std::vector<uint64_t>& episodes);
  // Hash over every arena's StateHash, in order.
  uint64_t StateHash() const;
  uint64_t EpisodeSeed(int arena, uint64_t episode) const;

 private:
  std::vector<Arena> arenas_;
  std::vector<uint64_t> episode_;
  std::vector<float> obs_;
  uint64_t seed_;
  ThreadPool pool_;
};

}  // namespace ddq
