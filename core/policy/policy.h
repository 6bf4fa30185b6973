// The policy library: a weight snapshot -> a greedy action (docs/ARCHITECTURE.md). The bridge, `ddq
// eval` and anything else that only acts load a policy here. It links neither Box2D nor learner
// code.
#pragma once

#include <string>

#include "core/config/run_config.h"
#include "core/nn/nn.h"
#include "snapshot.pb.h"

namespace ddq {

// A snapshot's Q-network as a usable policy, with the config it was trained with (its arena's
// action set and observation scales are the ones the network expects).
struct LoadedPolicy {
  DdqConfig config;
  nn::Mlp q;
  pb::Snapshot snapshot;
};

// Reads and verifies `snapshot_path`: the envelope, the embedded config and the Q-network's
// tensors against that config. Throws SnapshotError / ConfigError naming the file.
LoadedPolicy LoadPolicy(const std::string& snapshot_path);

// The same from envelope bytes held in memory (e.g. a download), named by `origin`.
LoadedPolicy ParsePolicy(const std::string& envelope_bytes, const std::string& origin);

// The other way: a Q-network and the config it acts in, as snapshot envelope bytes that
// ParsePolicy accepts (format 1, algorithm from the config, no world model, no evaluation).
std::string PolicySnapshotBytes(const DdqConfig& config, const nn::Mlp& q, uint64_t version,
                                const std::string& run_id = "");

}  // namespace ddq
