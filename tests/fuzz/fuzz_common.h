// What the fuzz targets (tests/fuzz, docs/FUZZING.md) and their seed generator share: the
// one-byte selectors at the front of an input, and the small run configuration the snapshot
// and checkpoint targets parse against.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/config/run_config.h"

namespace ddq::fuzz {

// fuzz_cdr: the first byte picks the wire type (modulo the count), the rest is its CDR payload
// (encapsulation header included), exactly what a DDS reader's decoder is handed.
enum CdrType : uint8_t {
  kTransitionBatch,
  kWeights,
  kEpisodeStats,
  kLearnerStatus,
  kBool,
  kTwist,
  kPose,
  kPoseStamped,
  kLayout,
  kRobotStatus,
  kBridgeStatus,
  kCdrTypes
};
inline constexpr const char* kCdrTypeNames[kCdrTypes] = {
    "TransitionBatch", "Weights", "EpisodeStats", "LearnerStatus", "Bool", "Twist", "Pose",
    "PoseStamped",     "Layout",  "RobotStatus",  "BridgeStatus"};

// fuzz_snapshot and fuzz_checkpoint: the first byte's low bit says what the rest is.
enum FileMode : uint8_t {
  kEnvelope = 0,  // the file's bytes, envelope and all (magic, checksum, kind, payload)
  kPayload = 1,   // only the payload: the target wraps it in a valid envelope first, so the
                  // fuzzer gets past the checksum to the protobuf and what reads it
};

// fuzz_yaml: the first byte's low bit picks the parser.
enum YamlMode : uint8_t {
  kLayoutYaml = 0,  // ParseLayouts against the default arena
  kConfigYaml = 1,  // LoadConfigText, then LoadStoredConfig and ConfigEntries on the same text
};

// A run small enough that a checkpoint is a few kilobytes: one arena, 8-neuron networks, a
// 32-transition replay. The checkpoint target resumes against it, the generator writes it.
inline std::vector<std::string> SmallRunSets() {
  return {"run.arenas=1",
          "run.threads=1",
          "learner.q_hidden=8",
          "learner.q_layers=1",
          "learner.model_hidden=8",
          "learner.model_layers=1",
          "learner.replay_capacity=32",
          "learner.batch_size=4",
          "learner.model_batch_size=4",
          "learner.learning_starts=4"};
}
inline DdqConfig SmallRunConfig() { return LoadConfigText("", "fuzz", SmallRunSets()); }

inline std::string Bytes(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace ddq::fuzz
