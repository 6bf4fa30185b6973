#include "core/sim/vec_arena.h"

#include <cstring>
#include <stdexcept>
#include <string>

#include "core/base/rng.h"

namespace ddq {

VecArena::VecArena(const ArenaDef& def, int num_arenas, uint64_t seed, int threads)
    : episode_(num_arenas, 0),
      obs_(size_t(num_arenas) * kNumRobots * kObsDim),
      seed_(seed),
      pool_(threads) {
  arenas_.reserve(num_arenas);
  for (int i = 0; i < num_arenas; ++i) arenas_.emplace_back(def);
  pool_.ParallelFor(num_arenas, [&](int b, int e) {
    for (int i = b; i < e; ++i) {
      arenas_[i].Reset(EpisodeSeed(i, 0));
      arenas_[i].Observe(&obs_[size_t(i) * kNumRobots * kObsDim]);
    }
  });
}

uint64_t VecArena::EpisodeSeed(int arena, uint64_t episode) const {
  return MixSeed(seed_, uint64_t(arena), episode);
}

void VecArena::Step(const int* actions, VecStep* out) {
  const int m = size();
  const size_t per = size_t(kNumRobots) * kObsDim;
  out->next_obs.resize(size_t(m) * per);
  out->reward.resize(size_t(m) * kNumRobots);
  out->done.assign(m, 0);
  out->finished.clear();
  std::vector<EpisodeStats> stats(m);
  pool_.ParallelFor(m, [&](int b, int e) {
    for (int i = b; i < e; ++i) {
      Arena& a = arenas_[i];
      const bool done = a.Step(actions + i * kNumRobots, &out->reward[size_t(i) * kNumRobots]);
      a.Observe(&out->next_obs[i * per]);
      if (done) {
        out->done[i] = 1;
        stats[i] = a.stats();
        a.Reset(EpisodeSeed(i, ++episode_[i]));
        a.Observe(&obs_[i * per]);
      } else {
        std::memcpy(&obs_[i * per], &out->next_obs[i * per], per * sizeof(float));
      }
    }
  });
  for (int i = 0; i < m; ++i)
    if (out->done[i]) out->finished.push_back(stats[i]);
}

void VecArena::RestoreEpisodes(const std::vector<uint64_t>& episodes) {
  if (episodes.size() != arenas_.size())
    throw std::invalid_argument("RestoreEpisodes: " + std::to_string(episodes.size()) +
                                " episode counters for " + std::to_string(arenas_.size()) +
                                " arenas");
  for (int i = 0; i < size(); ++i) {
    episode_[i] = episodes[i];
    arenas_[i].Reset(EpisodeSeed(i, episode_[i]));
    arenas_[i].Observe(&obs_[size_t(i) * kNumRobots * kObsDim]);
  }
}

uint64_t VecArena::StateHash() const {
  uint64_t h = 0xCBF29CE484222325ull;
  for (const Arena& a : arenas_) h = (h ^ a.StateHash()) * 0x100000001B3ull;
  return h;
}

}  // namespace ddq
