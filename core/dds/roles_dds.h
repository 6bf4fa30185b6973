// The DDS implementations of the role interfaces (core/roles/roles.h) on the training topics:
// each owns its endpoints on a participant that outlives it. Everything that arrives is
// validated (core/dds/wire_check.h) before a role sees it; bad samples are counted and dropped.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/config/run_config.h"
#include "core/dds/dds.h"
#include "core/dds/pinning.h"
#include "core/nn/nn.h"
#include "core/roles/roles.h"
#include "trainingPubSubTypes.h"

namespace ddq {

// An actor's weights: ddq/weights (the newest valid, newer than the current) and the learner's
// progress from ddq/learner_status, from the one learner it follows (LearnerPin: the run of
// service.run_id, or the first heard; one learner of it at a time). Other runs' and other
// learners' samples are counted as foreign; weights stamped implausibly far in the future are
// refused.
class DdsWeightSource : public WeightSource {
 public:
  // `layer_sizes`: the Q-network this actor expects; `who` names it in logs ("actor 3").
  DdsWeightSource(dds::Participant& p, const std::vector<int>& layer_sizes, std::string who,
                  const ServiceDef& service);
  bool Update() override;
  const nn::Mlp* weights() const override { return have_ ? &net_ : nullptr; }
  uint64_t version() const override { return version_; }
  LearnerProgress progress() const override { return progress_; }
  // Invalid or implausible weights, and samples of either topic that did not decode.
  uint64_t rejected() const override {
    return rejected_ + weights_.malformed() + status_.malformed();
  }
  uint64_t foreign() const override { return foreign_; }
  void Wait(double seconds) override { weights_.Wait(seconds); }
  // The run and learner followed ("" / 0 until one is heard).
  const LearnerPin& pin() const { return pin_; }

 private:
  // Counts and logs (the first few of) a sample the pin turns away; true when it may be used.
  bool Follow(const char* what, const std::string& run_id, uint64_t learner_id);
  // Takes checked weights of the followed learner when they are newer.
  void Apply(const wire::Weights& w);

  std::string who_;
  double max_clock_ahead_seconds_;
  // Depth 8, not 1: a burst of bad samples must not push a good one out unseen.
  dds::Reader<wire::Weights, wire::WeightsPubSubType> weights_;
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status_;
  LearnerPin pin_;
  nn::Mlp net_;
  wire::Weights sample_, candidate_;
  uint64_t version_ = 0, rejected_ = 0, foreign_ = 0;
  bool have_ = false, have_candidate_ = false, newer_ = false;
  LearnerProgress progress_;
};

// An actor's experience: ddq/transitions (reliable, KEEP_ALL within `history_depth`, so a full
// learner holds the write back) and ddq/episodes.
// Every sample carries the run of `pin` (the learner the actor follows) and this sink's random
// instance id, by which the learner tells two processes with one actor id apart.
class DdsExperienceSink : public ExperienceSink {
 public:
  // `member`: the learner group member this actor feeds (service.group_member; 0 alone).
  DdsExperienceSink(dds::Participant& p, int history_depth, const LearnerPin& pin, int member = 0);
  bool Ready() const override { return transitions_.matched() > 0; }
  Result Send(const ExperienceBatch& batch) override;
  void Episode(const EpisodeReport& episode) override;

 private:
  dds::Writer<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions_;
  dds::Writer<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes_;
  const LearnerPin& pin_;
  uint64_t instance_ = RandomId64();
  wire::TransitionBatch wire_batch_;
};

// A learner's experience. Batches that fail CheckTransitionBatch and episodes that fail
// CheckEpisodeStats are counted and dropped (with a log line naming the actor); so are those of
// another run, and those of an actor id over service.actors (foreign). An actor id two live
// processes publish under is logged and counted (actors_duplicate).
class DdsExperienceSource : public ExperienceSource {
 public:
  // `member`: the learner group member this is (0 alone): its actors' transitions topic. Only
  // member 0 reads the episodes (`episodes` false: no reader, TakeEpisode finds nothing).
  DdsExperienceSource(dds::Participant& p, int num_actions, int history_depth, int max_actors,
                      int member = 0, bool episodes = true);
  // The run whose samples are taken; nothing is taken before this is called.
  void Pin(std::string run_id) { run_id_ = std::move(run_id); }
  bool TakeBatch(ExperienceBatch* out) override;
  bool TakeEpisode(EpisodeReport* out) override;
  bool Wait(double seconds) override { return transitions_.Wait(seconds); }
  uint64_t batches_received() const { return batches_received_; }
  // Invalid, or not decodable at all (bad CDR, over the payload cap).
  uint64_t batches_invalid() const { return batches_invalid_ + transitions_.malformed(); }
  uint64_t episodes_invalid() const {
    return episodes_invalid_ + (episodes_ ? episodes_->malformed() : 0);
  }
  uint64_t batches_foreign() const { return batches_foreign_; }
  uint64_t episodes_foreign() const { return episodes_foreign_; }
  uint32_t actors_duplicate() const { return roster_.duplicates(); }

 private:
  // "" when a sample of (run, actor, instance) is this run's, else why not (and the roster
  // hears of it).
  std::string Foreign(const std::string& run_id, uint32_t actor, uint64_t instance);

  int num_actions_;
  std::string run_id_;
  ActorRoster roster_;
  dds::Reader<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions_;
  std::unique_ptr<dds::Reader<wire::EpisodeStats, wire::EpisodeStatsPubSubType>> episodes_;
  wire::TransitionBatch wire_batch_;
  uint64_t batches_received_ = 0, batches_invalid_ = 0, episodes_invalid_ = 0;
  uint64_t batches_foreign_ = 0, episodes_foreign_ = 0;
};

// A learner's weights on ddq/weights (reliable, transient-local, depth 1), signed with its run
// and learner id.
class DdsWeightPublisher : public WeightPublisher {
 public:
  DdsWeightPublisher(dds::Participant& p, uint64_t learner_id);
  void Pin(std::string run_id) { run_id_ = std::move(run_id); }
  void Publish(const nn::Mlp& net, uint64_t version, uint64_t updates) override;

 private:
  dds::Writer<wire::Weights, wire::WeightsPubSubType> weights_;
  uint64_t learner_id_;
  std::string run_id_;
};

}  // namespace ddq
