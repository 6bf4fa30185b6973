// A policy's Q-network as an ONNX model, so that a robot-side runtime (onnxruntime, or any other
// ONNX runtime) can act from one file without this project's code (docs/MODEL_SERVER.md).
//
// The graph: input "obs" float [N, 30] (N symbolic), then for each Linear layer a Gemm with
// transB=1 over the snapshot's (out, in) weights and its bias, with a Relu between layers and
// none after the last, and output "q" float [N, |A|]. The greedy action is argmax over q's row.
// IR version 8, default-domain opset 13. The initializers keep the snapshot's tensor names
// ("q.0.weight", "q.0.bias", ...), float32 in raw_data, little-endian.
//
// metadata_props (every value is text; the JSON ones are objects or arrays):
//   ddq.actions          JSON [[ax, ay], ...]: the acceleration (m/s^2) of each action index
//   ddq.action_set       JSON {directions, magnitudes, acceleration, num_actions}
//   ddq.observation      JSON: the 30-float layout (name, offset, size, divisor, meaning per
//                        block) and its scales (position_scale, velocity_scale, lidar_range,
//                        field size and centre)
//   ddq.dynamics         JSON: the velocity model an action drives (decision_dt, damping,
//                        max_speed, lowpass_time_constant)
//   ddq.layers           JSON [30, hidden..., |A|]
//   ddq.policy_version, ddq.updates, ddq.env_steps, ddq.episodes   decimal integers
//   ddq.algorithm        "dqn" or "ddq"
//   ddq.snapshot_sha256  lower-case hex SHA-256 of the serialized pb::Snapshot (the payload
//                        whose checksum the snapshot file's envelope records)
//   ddq.eval             JSON evaluation metrics, when the snapshot has them
//   ddq.config_yaml      the fully resolved config the policy was trained with
#pragma once

#include <string>

#include "core/policy/policy.h"

namespace ddq {

// The policy's Q-network as a serialized ONNX ModelProto (see docs/MODEL_SERVER.md).
// Throws std::invalid_argument when the network does not fit the config (30 inputs, |A| outputs).
std::string ExportOnnx(const LoadedPolicy& policy);

// ExportOnnx written to `path` atomically; throws std::runtime_error naming the path on failure.
// The bytes go to a temporary "<path>.tmp.<pid>.<n>" in the same directory, which is fsynced,
// renamed over `path`, and the directory fsynced; on failure the temporary is removed and
// whatever was at `path` is left as it was.
void WriteOnnx(const LoadedPolicy& policy, const std::string& path);

}  // namespace ddq
