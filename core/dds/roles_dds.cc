#include "core/dds/roles_dds.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "core/base/clock.h"
#include "core/dds/codec.h"
#include "core/dds/wire_check.h"

namespace ddq {
namespace {

// The first few of a kind, then every 1000th: an intruder must not fill the disk with logs.
bool WorthLogging(uint64_t count) { return count <= 5 || count % 1000 == 0; }

}  // namespace

DdsWeightSource::DdsWeightSource(dds::Participant& p, const std::vector<int>& layer_sizes,
                                 std::string who, const ServiceDef& service)
    : who_(std::move(who)),
      max_clock_ahead_seconds_(service.max_clock_ahead_seconds),
      // Depth 64: without DDS Security, a peer flooding look-alike weights (150 a second in
      // Fault.AForeignParticipantCannotStopOrFreezeATrainRun) pushed the learner's one
      // transient-local sample out of an 8-deep history before a slow (ASan) actor took it,
      // and an actor with no data makes the learner publish no other.
      weights_(p, dds::kWeightsTopic, dds::Channel::kWeights, 64),
      // Depth 16: a burst of foreign statuses must not push the learner's own out unseen.
      status_(p, dds::kStatusTopic, dds::Channel::kStatus, 16),
      pin_(service.run_id, LearnerIdOf(service), service.learner_failover_seconds) {
  Rng init(0);
  net_ = nn::Mlp(layer_sizes, init);
}

bool DdsWeightSource::Follow(const char* what, const std::string& run_id, uint64_t learner_id) {
  const bool had = pin_.pinned();
  const LearnerPin::Verdict v = pin_.Check(run_id, learner_id, MonotonicSeconds());
  if (v == LearnerPin::Verdict::kFollow) {
    if (!had) spdlog::info("{}: following learner {:016x} of run '{}'", who_, learner_id, run_id);
    if (pin_.TakeSwitched()) {
      // A restarted learner resumes from its checkpoint: its versions may be below ours.
      spdlog::warn("{}: the learner went quiet; following learner {:016x} of run '{}'", who_,
                   learner_id, run_id);
      version_ = 0;
      // Its newest weights came while it was not followed; they are not sent again until it
      // learns, which it does only on batches acted with them.
      if (have_candidate_ && candidate_.learner_id() == learner_id) Apply(candidate_);
      have_candidate_ = false;
    }
    return true;
  }
  if (WorthLogging(++foreign_))
    spdlog::warn(
        "{}: ignored a {} sample ({} so far) from {} {:016x} of run '{}': it follows "
        "learner {:016x} of run '{}'",
        who_, what, foreign_, v == LearnerPin::Verdict::kOtherRun ? "a learner" : "another learner",
        learner_id, run_id, pin_.learner_id(), pin_.run_id());
  return false;
}

void DdsWeightSource::Apply(const wire::Weights& w) {
  // Anything not newer is a duplicate or a stale sample.
  if (have_ && w.version() <= version_) return;
  MlpFromWeights(w, &net_);
  version_ = w.version();
  have_ = true;
  newer_ = true;
}

bool DdsWeightSource::Update() {
  newer_ = false;
  while (weights_.Take(&sample_)) {
    std::string why = CheckWeights(sample_, net_.sizes());
    if (why.empty() && !PlausibleVersion(sample_.version(), WallMillis(), max_clock_ahead_seconds_))
      why = "version " + std::to_string(sample_.version()) + " is stamped more than " +
            fmt::format("{:.0f}", max_clock_ahead_seconds_) +
            " s ahead of this host's clock (service.max_clock_ahead_seconds)";
    if (!why.empty()) {
      if (WorthLogging(++rejected_)) spdlog::warn("{}: dropped weights sample: {}", who_, why);
      continue;
    }
    if (!Follow("weights", sample_.run_id().to_string(), sample_.learner_id())) {
      // Another learner of this run: kept, in case it is a restart that is followed next.
      if (sample_.run_id().to_string() == pin_.run_id())
        candidate_ = sample_, have_candidate_ = true;
      continue;
    }
    Apply(sample_);
  }
  wire::LearnerStatus s;
  while (status_.Take(&s)) {
    if (!CheckLearnerStatus(s).empty()) continue;
    if (!Follow("status", s.run_id().to_string(), s.learner_id())) continue;
    progress_.episodes = s.episodes();
    if (s.state() == wire::LEARNER_FINISHED) progress_.finished = true;
  }
  return newer_;
}

DdsExperienceSink::DdsExperienceSink(dds::Participant& p, int history_depth, const LearnerPin& pin,
                                     int member)
    : transitions_(p, dds::TransitionsTopic(member), dds::Channel::kTransitions, history_depth),
      episodes_(p, dds::kEpisodesTopic, dds::Channel::kEvents, 1000),
      pin_(pin) {}

ExperienceSink::Result DdsExperienceSink::Send(const ExperienceBatch& batch) {
  // With no learner matched (it is gone or restarting) a write would succeed and reach no
  // one: say so, so the batch is counted as dropped rather than as sent.
  if (transitions_.matched() == 0) return Result::kNobody;
  EncodeBatch(batch, &wire_batch_);
  wire_batch_.run_id(pin_.run_id());
  wire_batch_.actor_instance(instance_);
  // Reliable KEEP_ALL: write() blocks while the learner's buffers are full, then fails.
  if (transitions_.Write(wire_batch_)) return Result::kSent;
  return transitions_.matched() == 0 ? Result::kNobody : Result::kFull;
}

void DdsExperienceSink::Episode(const EpisodeReport& episode) {
  wire::EpisodeStats w;
  EncodeEpisode(episode, &w);
  w.run_id(pin_.run_id());
  w.actor_instance(instance_);
  episodes_.Write(w);
}

DdsExperienceSource::DdsExperienceSource(dds::Participant& p, int num_actions, int history_depth,
                                         int max_actors, int member, bool episodes)
    : num_actions_(num_actions),
      roster_(max_actors, 10.0),
      transitions_(p, dds::TransitionsTopic(member), dds::Channel::kTransitions, history_depth) {
  if (episodes)
    episodes_ = std::make_unique<dds::Reader<wire::EpisodeStats, wire::EpisodeStatsPubSubType>>(
        p, dds::kEpisodesTopic, dds::Channel::kEvents, 4096);
}

std::string DdsExperienceSource::Foreign(const std::string& run_id, uint32_t actor,
                                         uint64_t instance) {
  if (run_id != run_id_) return "it is of run '" + run_id + "', not '" + run_id_ + "'";
  std::string why = roster_.CheckId(actor);
  if (!why.empty()) return why;
  const double now = MonotonicSeconds();
  if (roster_.Saw(actor, instance, now)) {
    std::string ids;
    for (uint64_t i : roster_.LiveInstances(actor, now)) ids += fmt::format(" {:016x}", i);
    spdlog::error(
        "learner: two processes publish as actor {} (instances{}): give each actor its own "
        "--id; their batches are used, but their sequence counts and exploration overlap",
        actor, ids);
  }
  return "";
}

bool DdsExperienceSource::TakeBatch(ExperienceBatch* out) {
  while (transitions_.Take(&wire_batch_)) {
    ++batches_received_;
    if (run_id_.empty()) continue;  // not pinned yet: nothing is taken
    const std::string foreign = Foreign(wire_batch_.run_id().to_string(), wire_batch_.actor_id(),
                                        wire_batch_.actor_instance());
    if (!foreign.empty()) {
      if (WorthLogging(++batches_foreign_))
        spdlog::warn("learner: ignored a transition batch from actor {} ({} so far): {}",
                     wire_batch_.actor_id(), batches_foreign_, foreign);
      continue;
    }
    const std::string why = CheckTransitionBatch(wire_batch_, num_actions_);
    if (why.empty()) {
      DecodeBatch(wire_batch_, out);
      return true;
    }
    if (WorthLogging(++batches_invalid_))
      spdlog::warn("learner: dropped a transition batch from actor {} ({} so far): {}",
                   wire_batch_.actor_id(), batches_invalid_, why);
  }
  return false;
}

bool DdsExperienceSource::TakeEpisode(EpisodeReport* out) {
  wire::EpisodeStats e;
  while (episodes_ && episodes_->Take(&e)) {
    if (run_id_.empty()) continue;
    const std::string foreign = Foreign(e.run_id().to_string(), e.actor_id(), e.actor_instance());
    if (!foreign.empty()) {
      if (WorthLogging(++episodes_foreign_))
        spdlog::warn("learner: ignored episode stats from actor {} ({} so far): {}", e.actor_id(),
                     episodes_foreign_, foreign);
      continue;
    }
    const std::string why = CheckEpisodeStats(e);
    if (why.empty()) {
      DecodeEpisode(e, out);
      return true;
    }
    if (WorthLogging(++episodes_invalid_))
      spdlog::warn("learner: dropped episode stats from actor {}: {}", e.actor_id(), why);
  }
  return false;
}

DdsWeightPublisher::DdsWeightPublisher(dds::Participant& p, uint64_t learner_id)
    : weights_(p, dds::kWeightsTopic, dds::Channel::kWeights), learner_id_(learner_id) {}

void DdsWeightPublisher::Publish(const nn::Mlp& net, uint64_t version, uint64_t updates) {
  wire::Weights w;
  WeightsFromMlp(net, version, updates, &w);
  w.run_id(run_id_);
  w.learner_id(learner_id_);
  weights_.Write(w);
}

}  // namespace ddq
