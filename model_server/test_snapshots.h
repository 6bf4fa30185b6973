// Tests only: distinct, valid policy snapshots, made by re-stamping a real trained one.
#pragma once

#include <string>

#include "core/io/snapshot_io.h"

namespace ddq::testing {

// The envelope bytes of docs/results/service10min/best.ddq with its version, episodes, run id,
// creation time and evaluation replaced, so each (version, achievement, run) has its own bytes.
// `episodes` 0: version * 10.
inline std::string MakeSnapshot(uint64_t version, double achievement,
                                const std::string& run = "run-a", bool with_eval = true,
                                uint64_t episodes = 0) {
  static const pb::Snapshot base =
      ReadSnapshot(std::string(DDQ_SOURCE_DIR) + "/docs/results/service10min/best.ddq");
  pb::Snapshot s = base;
  s.set_version(version);
  s.set_episodes(episodes > 0 ? episodes : version * 10);
  s.set_run_id(run);
  s.set_created_unix_ms(1700000000000 + int64_t(version));
  if (with_eval) {
    s.mutable_eval()->set_episodes(100);
    s.mutable_eval()->set_achievement_rate(achievement);
    s.mutable_eval()->set_mean_reward(-10.0 * double(version));
  } else {
    s.clear_eval();
  }
  std::string payload;
  s.SerializeToString(&payload);
  return BuildEnvelope(kSnapshotKind, payload);
}

}  // namespace ddq::testing
