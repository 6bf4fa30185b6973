#include "core/dds/roles_dds.h"

#include <spdlog/spdlog.h>

#include "core/dds/codec.h"
#include "core/dds/wire_check.h"

namespace ddq {

DdsWeightSource::DdsWeightSource(dds::Participant& p, const std::vector<int>& layer_sizes,
                                 std::string who)
    : who_(std::move(who)),
      weights_(p, dds::kWeightsTopic, dds::Channel::kWeights, 8),
      status_(p, dds::kStatusTopic, dds::Channel::kStatus) {
  Rng init(0);
  net_ = nn::Mlp(layer_sizes, init);
}

bool DdsWeightSource::Update() {
  bool newer = false;
  while (weights_.Take(&sample_)) {
    const std::string why = CheckWeights(sample_, net_.sizes());
    if (!why.empty()) {
      ++rejected_;
      spdlog::warn("{}: dropped weights sample: {}", who_, why);
      continue;
    }
    // A restarted learner starts its versions where its checkpoint left them; anything not
    // newer is a duplicate or a stale sample.
    if (have_ && sample_.version() <= version_) continue;
    MlpFromWeights(sample_, &net_);
    version_ = sample_.version();
    have_ = true;
    newer = true;
  }
  wire::LearnerStatus s;
  while (status_.Take(&s)) {
    if (!CheckLearnerStatus(s).empty()) continue;
    progress_.episodes = s.episodes();
    if (s.state() == wire::LEARNER_FINISHED) progress_.finished = true;
  }
  return newer;
}

DdsExperienceSink::DdsExperienceSink(dds::Participant& p, int history_depth)
    : transitions_(p, dds::kTransitionsTopic, dds::Channel::kTransitions, history_depth),
      episodes_(p, dds::kEpisodesTopic, dds::Channel::kEvents, 1000) {}

ExperienceSink::Result DdsExperienceSink::Send(const ExperienceBatch& batch) {
  // With no learner matched (it is gone or restarting) a write would succeed and reach no
  // one: say so, so the batch is counted as dropped rather than as sent.
  if (transitions_.matched() == 0) return Result::kNobody;
  EncodeBatch(batch, &wire_batch_);
  // Reliable KEEP_ALL: write() blocks while the learner's buffers are full, then fails.
  if (transitions_.Write(wire_batch_)) return Result::kSent;
  return transitions_.matched() == 0 ? Result::kNobody : Result::kFull;
}

void DdsExperienceSink::Episode(const EpisodeReport& episode) {
  wire::EpisodeStats w;
  EncodeEpisode(episode, &w);
  episodes_.Write(w);
}

DdsExperienceSource::DdsExperienceSource(dds::Participant& p, int num_actions, int history_depth)
    : num_actions_(num_actions),
      transitions_(p, dds::kTransitionsTopic, dds::Channel::kTransitions, history_depth),
      episodes_(p, dds::kEpisodesTopic, dds::Channel::kEvents, 4096) {}

bool DdsExperienceSource::TakeBatch(ExperienceBatch* out) {
  while (transitions_.Take(&wire_batch_)) {
    ++batches_received_;
    const std::string why = CheckTransitionBatch(wire_batch_, num_actions_);
    if (why.empty()) {
      DecodeBatch(wire_batch_, out);
      return true;
    }
    ++batches_invalid_;
    if (batches_invalid_ <= 10 || batches_invalid_ % 1000 == 0)
      spdlog::warn("learner: dropped a transition batch from actor {} ({} so far): {}",
                   wire_batch_.actor_id(), batches_invalid_, why);
  }
  return false;
}

bool DdsExperienceSource::TakeEpisode(EpisodeReport* out) {
  wire::EpisodeStats e;
  while (episodes_.Take(&e)) {
    const std::string why = CheckEpisodeStats(e);
    if (why.empty()) {
      DecodeEpisode(e, out);
      return true;
    }
    ++episodes_invalid_;
    spdlog::warn("learner: dropped episode stats from actor {}: {}", e.actor_id(), why);
  }
  return false;
}

DdsWeightPublisher::DdsWeightPublisher(dds::Participant& p)
    : weights_(p, dds::kWeightsTopic, dds::Channel::kWeights) {}

void DdsWeightPublisher::Publish(const nn::Mlp& net, uint64_t version, uint64_t updates) {
  wire::Weights w;
  WeightsFromMlp(net, version, updates, &w);
  weights_.Write(w);
}

}  // namespace ddq
