// Validation and conversion of the training topics' samples (docs/SERVICE.md). A sample is data
// from the network: every field is checked before anything uses it, and a bad sample is dropped and
// counted by the caller with the reason these functions return.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/base/geometry.h"
#include "core/nn/nn_fwd.h"
#include "idl/training_fwd.h"

namespace ddq {

inline constexpr int kRectFloats = 5;  // cx, cy, half_x, half_y, angle
inline constexpr uint32_t kMaxBatchTransitions = 1u << 20;

// "" when the batch is well-formed for `num_actions` actions, else why not.
std::string CheckTransitionBatch(const wire::TransitionBatch& b, int num_actions);
// "" when the episode stats are plausible, else why not.
std::string CheckEpisodeStats(const wire::EpisodeStats& e);
// "warmup", "training", "finished", "stopping" (or "unknown").
const char* LearnerStateName(wire::LearnerState s);
// "" when the status is well-formed, else why not.
std::string CheckLearnerStatus(const wire::LearnerStatus& s);

// SHA-256 of the version (8 bytes little-endian), the layer sizes and the parameters.
std::array<uint8_t, 32> WeightsChecksum(const wire::Weights& w);
// "" when `w` has the layer sizes `expected`, finite parameters of the right count and a
// matching checksum, else why not.
std::string CheckWeights(const wire::Weights& w, const std::vector<int>& expected);

// The network as a weights sample (checksum filled in).
void WeightsFromMlp(const nn::Mlp& net, uint64_t version, uint64_t updates, wire::Weights* out);
// Loads checked weights into `net` (same shape; CheckWeights first).
void MlpFromWeights(const wire::Weights& w, nn::Mlp* net);

// One layout's static rectangles <-> the batch's float encoding.
void AppendRects(const Obb* rects, int n, std::vector<float>* out);
Obb RectAt(const std::vector<float>& rects, size_t index);

}  // namespace ddq
