#include "core/roles/in_process.h"

namespace ddq {

bool LiveWeights::Update() {
  const uint64_t v = version_fn_();
  const bool newer = first_ || v != version_;
  first_ = false;
  version_ = v;
  return newer;
}

void InProcessWeights::Publish(const nn::Mlp& net, uint64_t version, uint64_t) {
  pending_ = net;
  pending_version_ = version;
  have_pending_ = true;
}

bool InProcessWeights::Update() {
  if (!have_pending_ || (have_ && pending_version_ <= version_)) return false;
  current_ = pending_;
  version_ = pending_version_;
  have_ = true;
  have_pending_ = false;
  return true;
}

ExperienceSink::Result InProcessExperience::Send(const ExperienceBatch& batch) {
  batches_.push_back(batch);
  return Result::kSent;
}

bool InProcessExperience::TakeBatch(ExperienceBatch* out) {
  if (batches_.empty()) return false;
  *out = std::move(batches_.front());
  batches_.pop_front();
  return true;
}

bool InProcessExperience::TakeEpisode(EpisodeReport* out) {
  if (episodes_.empty()) return false;
  *out = episodes_.front();
  episodes_.pop_front();
  return true;
}

}  // namespace ddq
