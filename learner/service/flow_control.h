// The service learner's flow control (docs/SERVICE.md), a rate limiter in the manner of Reverb's:
// a Learn call (one direct update of batch_size, the model update, K planning updates) is
// allowed once per `batch_size * updates_per_step / samples_per_insert` inserted transitions,
// and transitions are taken off the wire only while inserts are at most `insert_slack` ahead
// of that ratio; otherwise they wait in the reliable KEEP_ALL buffers, which fill and hold the
// actors' writes back (backpressure). Pure bookkeeping: no DDS, no clock.
#pragma once

#include <cstdint>

#include "core/config/run_config.h"

namespace ddq {

class FlowControl {
 public:
  explicit FlowControl(const DdqConfig& cfg);

  bool LearnAllowed(int replay_size) const;
  bool InsertAllowed(int replay_size) const;
  void Inserted(uint64_t transitions) { inserted_ += transitions; }
  void Learned() { ++learn_calls_; }

  uint64_t inserted() const { return inserted_; }
  uint64_t learn_calls() const { return learn_calls_; }
  // Q samples per counted insert so far (0 before learning starts).
  double achieved_samples_per_insert() const;
  double target_samples_per_insert() const { return spi_; }
  // A resumed run carries on from its checkpoint's counts.
  void Restore(uint64_t inserted, uint64_t learn_calls);

 private:
  // Transitions that count towards the budget (learning starts later).
  double Counted() const { return double(inserted_) - double(learning_starts_); }

  int learning_starts_, insert_slack_;
  double unit_ = 64;  // Q samples per Learn call's direct updates
  double spi_ = 1;    // the target samples per insert
  uint64_t inserted_ = 0, learn_calls_ = 0;
};

}  // namespace ddq
