// fuzz_snapshot: a snapshot file as `ddq eval`, the bridge and the model server read one: the
// envelope (ParseSnapshot), then the policy (ParsePolicy: the embedded config and the
// Q-network's tensors against it), then one greedy decision on a zero observation, which is
// what a loaded policy is for. Input: a mode byte (fuzz_common.h FileMode), then the bytes.
#include <google/protobuf/stubs/logging.h>
#include <spdlog/spdlog.h>

#include "core/io/snapshot_io.h"
#include "core/observation/observation.h"
#include "core/policy/policy.h"
#include "core/policy/q_policy.h"
#include "tests/fuzz/fuzz_common.h"

// Protobuf logs every string field that is not UTF-8; at thousands of inputs a second that is
// most of the time. The parse result is what the target checks.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  spdlog::set_level(spdlog::level::off);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ddq;
  if (size < 1) return 0;
  std::string bytes = fuzz::Bytes(data + 1, size - 1);
  try {
    if ((data[0] & 1) == fuzz::kPayload) bytes = BuildEnvelope(kSnapshotKind, bytes);
    (void)ParseSnapshot(bytes, "fuzz");
    const LoadedPolicy p = ParsePolicy(bytes, "fuzz");
    const float obs[kObsDim] = {};
    int action = -1;
    GreedyActions(p.q, obs, 1, &action);
    if (action < 0 || action >= p.q.out_dim()) __builtin_trap();
  } catch (const SnapshotError&) {
  } catch (const ConfigError&) {
  }
  return 0;
}
