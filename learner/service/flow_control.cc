#include "learner/service/flow_control.h"

#include <algorithm>

namespace ddq {

FlowControl::FlowControl(const DdqConfig& c)
    : learning_starts_(c.learner.learning_starts), insert_slack_(c.service.insert_slack) {
  const LearnerDef& l = c.learner;
  unit_ = double(std::max(1, l.updates_per_step) * l.batch_size);
  // 0 = the synchronous trainer's ratio: updates_per_step * batch per step of all arenas.
  spi_ = c.service.samples_per_insert > 0
             ? c.service.samples_per_insert
             : double(l.updates_per_step * l.batch_size) / double(kNumRobots * c.run.arenas);
  if (spi_ <= 0) spi_ = unit_ / double(kNumRobots * c.run.arenas);
}

bool FlowControl::LearnAllowed(int replay_size) const {
  return replay_size >= learning_starts_ && double(learn_calls_) * unit_ < spi_ * Counted();
}

bool FlowControl::InsertAllowed(int replay_size) const {
  if (replay_size < learning_starts_) return true;
  return Counted() - double(learn_calls_) * unit_ / spi_ <= double(insert_slack_);
}

double FlowControl::achieved_samples_per_insert() const {
  return Counted() > 0 ? double(learn_calls_) * unit_ / Counted() : 0.0;
}

void FlowControl::Restore(uint64_t inserted, uint64_t learn_calls) {
  inserted_ = inserted;
  learn_calls_ = learn_calls;
}

}  // namespace ddq
