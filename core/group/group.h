// A learner group's collective operations (docs/SCALING.md, "The learner group"): P learner
// processes that train one set of networks together. Each computes the gradients of every update
// on its share of the batch; Average turns them into the whole batch's before the step, so every
// member takes the same step and the networks stay identical.
//
// Every member calls every operation, in the same order, with the same sizes. A group of one
// (SoloGroup) does nothing and costs nothing; MpiGroup (mpi_group.h) is the real one.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>

namespace ddq {

// A collective that cannot complete: a member died, or this process was told to stop while it
// waited. The networks are as they were after the last completed collective.
class GroupAborted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class LearnerGroup {
 public:
  virtual ~LearnerGroup() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Element-wise mean over the members, in place, the same bits on every member.
  virtual void Average(std::span<float> values) = 0;
  // Element-wise maximum over the members, in place.
  virtual void Max(std::span<int64_t> values) = 0;
  // Element-wise minimum over the members, in place.
  virtual void Min(std::span<int64_t> values) = 0;
  // Member 0's bytes to every member: `bytes` is resized to member 0's size.
  virtual void Broadcast(std::string* bytes) = 0;
  // Waits for every member.
  virtual void Barrier() = 0;
  bool leader() const { return rank() == 0; }
};

class SoloGroup final : public LearnerGroup {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void Average(std::span<float>) override {}
  void Max(std::span<int64_t>) override {}
  void Min(std::span<int64_t>) override {}
  void Broadcast(std::string*) override {}
  void Barrier() override {}
};

// Member `rank`'s share of `n` items split P ways: [begin, end). The first n % P members take
// one more.
struct Share {
  int begin = 0, end = 0;
  int count() const { return end - begin; }
};
inline Share ShareOf(int n, int rank, int size) {
  const int base = n / size, extra = n % size;
  const int begin = rank * base + (rank < extra ? rank : extra);
  return {begin, begin + base + (rank < extra ? 1 : 0)};
}

}  // namespace ddq
