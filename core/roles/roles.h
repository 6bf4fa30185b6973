// The role interfaces (docs/ARCHITECTURE.md), in the style of Acme's Actor / Learner /
// VariableSource. An actor sees a WeightSource and an ExperienceSink; a learner an ExperienceSource
// and a WeightPublisher. Each has a DDS implementation (core/dds/roles_dds.h) and an in-process one
// (core/roles/in_process.h), so the same actor runs in a test, in the synchronous trainer and
// across hosts.
#pragma once

#include <cstdint>

#include "core/nn/nn_fwd.h"
#include "core/roles/experience.h"

namespace ddq {

// What the learner last said of itself.
struct LearnerProgress {
  uint64_t episodes = 0;  // the run's episode count as the learner knows it
  bool finished = false;  // the budget is reached: it takes nothing more
};

// The latest versioned weights, as an actor acts with them.
class WeightSource {
 public:
  virtual ~WeightSource() = default;
  // Takes in whatever has arrived. Returns true when weights newer than before are current.
  virtual bool Update() = 0;
  // The current weights (nullptr before the first) and their version.
  virtual const nn::Mlp* weights() const = 0;
  virtual uint64_t version() const = 0;
  virtual LearnerProgress progress() const { return {}; }
  // Weights samples refused by validation so far.
  virtual uint64_t rejected() const { return 0; }
  // Weights and status samples of another run or another learner, ignored.
  virtual uint64_t foreign() const { return 0; }
  // Blocks up to `seconds` for something to arrive (returns at once where nothing can).
  virtual void Wait(double /*seconds*/) {}
};

// Where an actor's experience goes.
class ExperienceSink {
 public:
  enum class Result { kSent, kFull, kNobody };
  virtual ~ExperienceSink() = default;
  // True when a learner can hear a batch now.
  virtual bool Ready() const { return true; }
  // kSent; kFull: the learner is there but its buffers are (try again); kNobody: no learner.
  virtual Result Send(const ExperienceBatch& batch) = 0;
  virtual void Episode(const EpisodeReport& episode) = 0;
};

// Where a learner's experience comes from. Batches and episodes it hands out are well-formed:
// a transport that can carry bad data validates, counts and drops it first.
class ExperienceSource {
 public:
  virtual ~ExperienceSource() = default;
  virtual bool TakeBatch(ExperienceBatch* out) = 0;
  virtual bool TakeEpisode(EpisodeReport* out) = 0;
  // Blocks up to `seconds` for a batch; true when one is waiting.
  virtual bool Wait(double /*seconds*/) { return false; }
};

// Where a learner's weights go.
class WeightPublisher {
 public:
  virtual ~WeightPublisher() = default;
  virtual void Publish(const nn::Mlp& net, uint64_t version, uint64_t updates) = 0;
};

}  // namespace ddq
