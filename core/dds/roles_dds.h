// The DDS implementations of the role interfaces (core/roles/roles.h) on the training topics:
// each owns its endpoints on a participant that outlives it. Everything that arrives is
// validated (core/dds/wire_check.h) before a role sees it; bad samples are counted and dropped.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/config/run_config.h"
#include "core/dds/dds.h"
#include "core/roles/roles.h"
#include "trainingPubSubTypes.h"

namespace ddq {

// An actor's weights: ddq/weights (the newest valid, newer than the current) and the learner's
// progress from ddq/learner_status.
class DdsWeightSource : public WeightSource {
 public:
  // `layer_sizes`: the Q-network this actor expects; `who` names it in logs ("actor 3").
  DdsWeightSource(dds::Participant& p, const std::vector<int>& layer_sizes, std::string who);
  bool Update() override;
  const nn::Mlp* weights() const override { return have_ ? &net_ : nullptr; }
  uint64_t version() const override { return version_; }
  LearnerProgress progress() const override { return progress_; }
  // Invalid weights, and samples of either topic that did not decode.
  uint64_t rejected() const override {
    return rejected_ + weights_.malformed() + status_.malformed();
  }
  void Wait(double seconds) override { weights_.Wait(seconds); }

 private:
  std::string who_;
  // Depth 8, not 1: a burst of bad samples must not push a good one out unseen.
  dds::Reader<wire::Weights, wire::WeightsPubSubType> weights_;
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status_;
  nn::Mlp net_;
  wire::Weights sample_;
  uint64_t version_ = 0, rejected_ = 0;
  bool have_ = false;
  LearnerProgress progress_;
};

// An actor's experience: ddq/transitions (reliable, KEEP_ALL within `history_depth`, so a full
// learner holds the write back) and ddq/episodes.
class DdsExperienceSink : public ExperienceSink {
 public:
  DdsExperienceSink(dds::Participant& p, int history_depth);
  bool Ready() const override { return transitions_.matched() > 0; }
  Result Send(const ExperienceBatch& batch) override;
  void Episode(const EpisodeReport& episode) override;

 private:
  dds::Writer<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions_;
  dds::Writer<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes_;
  wire::TransitionBatch wire_batch_;
};

// A learner's experience. Batches that fail CheckTransitionBatch and episodes that fail
// CheckEpisodeStats are counted and dropped (with a log line naming the actor).
class DdsExperienceSource : public ExperienceSource {
 public:
  DdsExperienceSource(dds::Participant& p, int num_actions, int history_depth);
  bool TakeBatch(ExperienceBatch* out) override;
  bool TakeEpisode(EpisodeReport* out) override;
  bool Wait(double seconds) override { return transitions_.Wait(seconds); }
  uint64_t batches_received() const { return batches_received_; }
  // Invalid, or not decodable at all (bad CDR, over the payload cap).
  uint64_t batches_invalid() const { return batches_invalid_ + transitions_.malformed(); }
  uint64_t episodes_invalid() const { return episodes_invalid_ + episodes_.malformed(); }

 private:
  int num_actions_;
  dds::Reader<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions_;
  dds::Reader<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes_;
  wire::TransitionBatch wire_batch_;
  uint64_t batches_received_ = 0, batches_invalid_ = 0, episodes_invalid_ = 0;
};

// A learner's weights on ddq/weights (reliable, transient-local, depth 1).
class DdsWeightPublisher : public WeightPublisher {
 public:
  explicit DdsWeightPublisher(dds::Participant& p);
  void Publish(const nn::Mlp& net, uint64_t version, uint64_t updates) override;

 private:
  dds::Writer<wire::Weights, wire::WeightsPubSubType> weights_;
};

}  // namespace ddq
