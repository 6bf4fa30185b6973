#include "core/dds/pinning.h"

#include <chrono>
#include <random>

namespace ddq {

uint64_t RandomId64() {
  std::random_device rd;
  uint64_t id = 0;
  while (id == 0) id = (uint64_t(rd()) << 32) ^ uint64_t(rd());
  return id;
}

uint64_t WallMillis() {
  return uint64_t(std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count());
}

bool PlausibleVersion(uint64_t version, uint64_t now_ms, double ahead_seconds) {
  return (version >> 20) <= now_ms + uint64_t(ahead_seconds * 1000.0);
}

LearnerPin::Verdict LearnerPin::Check(const std::string& run_id, uint64_t learner_id,
                                      double now_seconds) {
  if (run_id_.empty()) run_id_ = run_id;  // the first learner heard names the run
  if (run_id != run_id_) return Verdict::kOtherRun;
  if (fixed_ && learner_id != learner_id_) return Verdict::kOtherLearner;
  if (!have_learner_ || learner_id == learner_id_) {
    have_learner_ = true;
    learner_id_ = learner_id;
    last_heard_ = now_seconds;
    return Verdict::kFollow;
  }
  // Another learner of this run: a restart once the current one has gone quiet, else an
  // impostor (or a second learner started on the same run by mistake).
  if (now_seconds - last_heard_ < failover_seconds_) return Verdict::kOtherLearner;
  learner_id_ = learner_id;
  last_heard_ = now_seconds;
  switched_ = true;
  return Verdict::kFollow;
}

std::string ActorRoster::CheckId(uint32_t id) const {
  if (max_actors_ > 0 && id >= uint32_t(max_actors_))
    return "actor id " + std::to_string(id) + " is not below service.actors (" +
           std::to_string(max_actors_) + ")";
  return "";
}

bool ActorRoster::Saw(uint32_t id, uint64_t instance, double now_seconds) {
  auto& instances = seen_[id];
  Sightings& me =
      instances.try_emplace(instance, Sightings{now_seconds, now_seconds}).first->second;
  me.last = now_seconds;
  // Forget instances that have gone quiet: a restarted actor's old self.
  for (auto it = instances.begin(); it != instances.end();)
    it = now_seconds - it->second.last > live_seconds_ ? instances.erase(it) : std::next(it);
  if (duplicate_ids_.count(id)) return false;
  // Two processes at once send in turn: one is heard again after the other's first sample. A
  // restart's old instance was last heard before its successor's first.
  for (const auto& [other, o] : instances) {
    if (other == instance) continue;
    const bool interleaved =
        (o.first < me.first && me.first <= o.last) || (me.first < o.first && o.first <= me.last);
    if (interleaved) {
      duplicate_ids_[id] = true;
      return true;
    }
  }
  return false;
}

std::vector<uint64_t> ActorRoster::LiveInstances(uint32_t id, double now_seconds) const {
  std::vector<uint64_t> out;
  const auto it = seen_.find(id);
  if (it == seen_.end()) return out;
  for (const auto& [instance, t] : it->second)
    if (now_seconds - t.last <= live_seconds_) out.push_back(instance);
  return out;
}

}  // namespace ddq
