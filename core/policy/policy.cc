#include "core/policy/policy.h"

#include "core/io/nn_snapshot.h"
#include "core/io/snapshot_io.h"
#include "core/policy/q_policy.h"

namespace ddq {
namespace {

LoadedPolicy FromSnapshot(pb::Snapshot snapshot, const std::string& origin) {
  DdqConfig config = LoadStoredConfig(snapshot.config_yaml(), origin + " (embedded config)");
  nn::Mlp q =
      MlpFromTensors(snapshot.q_network(), QLayerSizes(config.learner, config.arena.NumActions()),
                     "q", origin + " q_network");
  return {std::move(config), std::move(q), std::move(snapshot)};
}

}  // namespace

LoadedPolicy LoadPolicy(const std::string& path) { return FromSnapshot(ReadSnapshot(path), path); }

LoadedPolicy ParsePolicy(const std::string& bytes, const std::string& origin) {
  return FromSnapshot(ParseSnapshot(bytes, origin), origin);
}

std::string PolicySnapshotBytes(const DdqConfig& config, const nn::Mlp& q, uint64_t version,
                                const std::string& run_id) {
  pb::Snapshot s;
  s.set_format_version(1);
  s.set_version(version);
  s.set_algorithm(Name(config.learner.algorithm));
  s.set_config_yaml(ConfigToYaml(config));
  s.set_run_id(run_id);
  MlpToTensors(q, "q", s.mutable_q_network());
  std::string payload;
  if (!s.SerializeToString(&payload))
    throw SnapshotError("policy snapshot", "cannot serialize (over 2 GiB?)");
  return BuildEnvelope(kSnapshotKind, payload);
}

}  // namespace ddq
