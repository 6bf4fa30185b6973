// Experience replay of real transitions: a fixed-capacity ring, one transition per robot-step.
// Each transition keeps the static rectangles of its layout so the structured world model can
// recompute the lidar at imagined positions.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/base/geometry.h"
#include "core/base/rng.h"
#include "core/config/arena_def.h"
#include "core/observation/observation.h"

namespace ddq {

// A batch in the networks' layout: one column per transition.
struct Batch {
  std::vector<float> obs;       // kObsDim x n, column-major (transition k at obs[k * kObsDim])
  std::vector<float> next_obs;  // kObsDim x n
  std::vector<int> action;      // n
  std::vector<float> reward;    // n
  std::vector<float> terminal;  // n; 1 when the next state is terminal (no bootstrap)
  std::vector<uint32_t> index;  // n; replay slots the batch came from (real transitions only)
  int size() const { return int(action.size()); }
  void Resize(int n);
};

class ReplayBuffer {
 public:
  explicit ReplayBuffer(int capacity);

  int capacity() const { return capacity_; }
  int size() const { return size_; }
  uint64_t added() const { return added_; }  // every Add, including overwritten ones

  void Add(const float* obs, int action, float reward, const float* next_obs, bool terminal,
           const StaticRectSet& rects);
  // Uniform sample with replacement into `out` (resized to n); needs size() > 0.
  void Sample(int n, Rng& rng, Batch* out) const;
  // Uniform sample of start states only (obs and rects), for imagined rollouts.
  void SampleStates(int n, Rng& rng, std::vector<float>* obs,
                    std::vector<StaticRectSet>* rects) const;

  const float* obs(int slot) const { return &obs_[size_t(slot) * kObsDim]; }
  const StaticRectSet& rects(int slot) const { return rects_[slot]; }

  // Empties the buffer (capacity and the count of every Add kept).
  void Clear() {
    size_ = 0;
    next_ = 0;
  }
  // Adds every transition `other` holds, oldest first (a learner group's shards, merged on a
  // resume with fewer members); the oldest of this buffer's go when it is full.
  void AppendFrom(const ReplayBuffer& other);

  // Bit-exact serialisation for checkpoints; Restore throws std::runtime_error on a mismatch.
  std::string Serialize() const;
  void Restore(const std::string& bytes);
  // Serialize().size() for a buffer of `capacity`, whatever it holds (the whole ring is written).
  static uint64_t SerializedBytes(int capacity);
  // "" when every stored transition's action is in [0, num_actions), else why not. A restored
  // buffer is data from a file: an action outside the Q-network's outputs would only be found
  // by the first update that samples it (found by tests/fuzz's checkpoint target).
  std::string Check(int num_actions) const;

 private:
  int capacity_;
  int size_ = 0;
  int next_ = 0;
  uint64_t added_ = 0;
  std::vector<float> obs_, next_obs_, reward_, terminal_;
  std::vector<int32_t> action_;
  std::vector<StaticRectSet> rects_;
};

}  // namespace ddq
