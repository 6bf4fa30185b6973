// What a learner says about itself as it trains, all from its status sample:
//   - the status as JSON (the run summary, and each line of <out>/metrics.jsonl);
//   - its Prometheus page (ddq_learner_*), with the few gauges the sample does not carry;
//   - <out>/metrics.jsonl and <out>/progress.csv, appended to as the run goes.
#pragma once

#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "idl/training_fwd.h"

namespace ddq {

// Every field of the status by name; `state` as its name; the newest evaluation, when there is
// one, as "eval": {"episode": E, <metric>: value, ...}.
nlohmann::json LearnerStatusJson(const wire::LearnerStatus& s);
// One metric of the status's newest evaluation, by name (0 when the sample does not carry it).
double StatusEvalMetric(const wire::LearnerStatus& s, const std::string& name);

// Learner state that is not in the status sample.
struct LearnerGauges {
  uint64_t replay_size = 0, replay_capacity = 0;
  double checkpoint_age_seconds = -1;  // -1: none written yet by this process
  double reward_model_loss = 0;        // the status carries the transition model's loss only
  double plan_loss = 0;
  uint64_t write_failures = 0;  // checkpoints and eval snapshots this process could not write
};
// The learner's Prometheus page: counters for what only grows (episodes, inserts, updates,
// drops by reason), gauges for rates, losses, lag, replay and the newest evaluation.
std::string LearnerMetricsPage(const wire::LearnerStatus& s, const LearnerGauges& g);

// <dir>/metrics.jsonl (one LearnerStatusJson per line) and <dir>/progress.csv (one row of the
// figures a person plots), appended to: a resumed run carries on its earlier rows. Each row is
// flushed as it is written, so a reader (or a crash) sees whole rows only. Write errors are
// logged once and do not stop training.
class ProgressFiles {
 public:
  explicit ProgressFiles(const std::string& dir);
  void Write(const wire::LearnerStatus& s, const LearnerGauges& g);
  static const char* CsvHeader();

 private:
  std::ofstream jsonl_, csv_;
  std::string dir_;
  bool warned_ = false;
};

}  // namespace ddq
