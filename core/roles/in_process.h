// In-process implementations of the role interfaces (core/roles/roles.h): one process, no
// transport, nothing copied that need not be.
#pragma once

#include <deque>
#include <functional>

#include "core/nn/nn.h"
#include "core/roles/roles.h"

namespace ddq {

// A WeightSource over a network that lives elsewhere in the process (e.g. the learner's own),
// with its version read from `version` on every Update.
class LiveWeights : public WeightSource {
 public:
  LiveWeights(const nn::Mlp& net, std::function<uint64_t()> version,
              std::function<LearnerProgress()> progress = {})
      : net_(net), version_fn_(std::move(version)), progress_fn_(std::move(progress)) {}
  bool Update() override;
  const nn::Mlp* weights() const override { return &net_; }
  uint64_t version() const override { return version_; }
  LearnerProgress progress() const override {
    return progress_fn_ ? progress_fn_() : LearnerProgress{};
  }

 private:
  const nn::Mlp& net_;
  std::function<uint64_t()> version_fn_;
  std::function<LearnerProgress()> progress_fn_;
  uint64_t version_ = 0;
  bool first_ = true;
};

// A WeightPublisher and WeightSource pair: publishing copies the weights in, Update swaps the
// newest into the source's own network.
class InProcessWeights : public WeightSource, public WeightPublisher {
 public:
  void Publish(const nn::Mlp& net, uint64_t version, uint64_t updates) override;
  bool Update() override;
  const nn::Mlp* weights() const override { return have_ ? &current_ : nullptr; }
  uint64_t version() const override { return version_; }
  LearnerProgress progress() const override { return progress_; }
  void set_progress(const LearnerProgress& p) { progress_ = p; }

 private:
  nn::Mlp pending_, current_;
  uint64_t pending_version_ = 0, version_ = 0;
  bool have_pending_ = false, have_ = false;
  LearnerProgress progress_;
};

// An ExperienceSink and ExperienceSource pair: a queue.
class InProcessExperience : public ExperienceSink, public ExperienceSource {
 public:
  Result Send(const ExperienceBatch& batch) override;
  void Episode(const EpisodeReport& episode) override { episodes_.push_back(episode); }
  bool TakeBatch(ExperienceBatch* out) override;
  bool TakeEpisode(EpisodeReport* out) override;
  size_t pending_batches() const { return batches_.size(); }

 private:
  std::deque<ExperienceBatch> batches_;
  std::deque<EpisodeReport> episodes_;
};

}  // namespace ddq
