// Whom each process listens to on the training domain. Without DDS Security
// anyone on the domain can write any topic, so every sample carries who sent it: the run id
// (one per training run, kept across the learner's restarts), the learner's id (one per learner
// process) or the actor's instance (one per actor process). These classes decide, from those
// fields alone, what a receiver keeps; they hold no DDS and take the time as an argument, so
// they are tested without a network. They stop accidents (two runs on one domain, a stale
// learner, a second actor started with a live one's id) and naive intruders; a peer that copies
// the run id it sees on the wire is stopped only by DDS Security (docs/SECURITY.md).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace ddq {

// A fresh random id (never 0): a learner's id, an actor's instance.
uint64_t RandomId64();

// Weights versions are stamped with the learner's wall clock (milliseconds since 1970 << 20).
// A version more than `ahead_seconds` in the future of `now_ms` is not from a real learner: an
// intruder's 2^64 - 1 would freeze every actor, since only newer versions are taken.
bool PlausibleVersion(uint64_t version, uint64_t now_ms, double ahead_seconds);
uint64_t WallMillis();

// An actor's (or the bridge's, or the launcher's) choice of learner. It follows one learner of
// one run: the configured run id, or when none is configured the run of the first learner it
// hears. A configured `learner_id` (not 0) is the only learner it ever follows (`ddq train`
// starts its actors so). Otherwise it follows the first learner of the run it hears, and
// another learner of the run (a restarted one) only after the current one has been silent for
// `failover_seconds`.
class LearnerPin {
 public:
  enum class Verdict { kFollow, kOtherRun, kOtherLearner };
  LearnerPin(std::string run_id, uint64_t learner_id, double failover_seconds)
      : run_id_(std::move(run_id)),
        failover_seconds_(failover_seconds),
        learner_id_(learner_id),
        fixed_(learner_id != 0) {}

  // What to do with a sample from learner `learner_id` of run `run_id`, heard at `now_seconds`
  // (any monotonic clock). kFollow also refreshes the current learner's liveness.
  Verdict Check(const std::string& run_id, uint64_t learner_id, double now_seconds);

  const std::string& run_id() const { return run_id_; }
  uint64_t learner_id() const { return learner_id_; }
  bool pinned() const { return have_learner_; }
  // True (once) after Check switched to another learner: the receiver restarts its version
  // order, since a new learner may resume from an older checkpoint.
  bool TakeSwitched() {
    const bool s = switched_;
    switched_ = false;
    return s;
  }

 private:
  std::string run_id_;
  double failover_seconds_;
  uint64_t learner_id_;
  bool fixed_;
  bool have_learner_ = false, switched_ = false;
  double last_heard_ = 0;
};

// The learner's view of the actors that feed it: actor ids over the configured count are
// refused, and an id that two processes (two instances) publish under at once is reported.
class ActorRoster {
 public:
  // `max_actors` 0: any id; `live_seconds`: an instance counts as live this long after its
  // last sample (a restarted actor's old instance goes quiet, and is not a duplicate).
  ActorRoster(int max_actors, double live_seconds)
      : max_actors_(max_actors), live_seconds_(live_seconds) {}

  // "" when a sample of actor `id` may be used, else why not.
  std::string CheckId(uint32_t id) const;
  // Records a sample of (id, instance) at `now_seconds`. True when this reveals a new
  // duplicate: two live instances of `id` send in turn (one is heard again after the other's
  // first sample). An instance that follows another, as a restarted actor follows the one that
  // died, is not one, however soon it comes.
  bool Saw(uint32_t id, uint64_t instance, double now_seconds);
  // Ids ever seen with two live instances sending in turn.
  uint32_t duplicates() const { return uint32_t(duplicate_ids_.size()); }
  // The other live instances of `id`, for a log line.
  std::vector<uint64_t> LiveInstances(uint32_t id, double now_seconds) const;

 private:
  int max_actors_;
  double live_seconds_;
  struct Sightings {
    double first, last;
  };
  std::map<uint32_t, std::map<uint64_t, Sightings>> seen_;  // id -> instance -> when
  std::map<uint32_t, bool> duplicate_ids_;
};

}  // namespace ddq
