#include "core/dds/wire_check.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/config/arena_def.h"
#include "core/io/sha256.h"
#include "core/nn/nn.h"
#include "training.h"

namespace ddq {
namespace {

// Observations are normalised to a few units; anything far outside is not from an arena.
constexpr float kObsBound = 1000.0f;
constexpr float kRewardBound = 1e6f;
constexpr float kGeometryBound = 1000.0f;

bool AllFinite(const std::vector<float>& v, float bound) {
  for (float x : v)
    if (!std::isfinite(x) || std::fabs(x) > bound) return false;
  return true;
}

std::string Count(const char* what, size_t got, size_t want) {
  return std::string(what) + " has " + std::to_string(got) + " values, expected " +
         std::to_string(want);
}

std::string Join(const std::vector<int64_t>& v) {
  std::string out;
  for (size_t k = 0; k < v.size(); ++k) {
    if (k) out.push_back('-');
    out.append(std::to_string(v[k]));
  }
  return out;
}

}  // namespace

std::string CheckTransitionBatch(const wire::TransitionBatch& b, int num_actions) {
  const size_t n = b.count();
  if (n == 0 || n > kMaxBatchTransitions)
    return "count " + std::to_string(n) + " is not in [1, " + std::to_string(kMaxBatchTransitions) +
           "]";
  if (b.obs().size() != n * kObsDim) return Count("obs", b.obs().size(), n * kObsDim);
  if (b.next_obs().size() != n * kObsDim)
    return Count("next_obs", b.next_obs().size(), n * kObsDim);
  if (b.action().size() != n) return Count("action", b.action().size(), n);
  if (b.reward().size() != n) return Count("reward", b.reward().size(), n);
  if (b.terminal().size() != n) return Count("terminal", b.terminal().size(), n);
  if (b.layout().size() != n) return Count("layout", b.layout().size(), n);
  const size_t floats = b.rects().size();
  const size_t per_layout = size_t(kNumBoxes + kMaxObstacles) * kRectFloats;
  if (floats == 0 || floats % per_layout != 0)
    return "rects has " + std::to_string(floats) + " values, not a positive multiple of " +
           std::to_string(per_layout);
  const size_t layouts = floats / per_layout;
  if (!AllFinite(b.obs(), kObsBound)) return "obs holds a non-finite or out-of-range value";
  if (!AllFinite(b.next_obs(), kObsBound))
    return "next_obs holds a non-finite or out-of-range value";
  if (!AllFinite(b.reward(), kRewardBound))
    return "reward holds a non-finite or out-of-range value";
  if (!AllFinite(b.rects(), kGeometryBound))
    return "rects holds a non-finite or out-of-range value";
  // A box always has a size; an obstacle slot either has one or is absent: all zero.
  for (size_t r = 0; r < floats; r += kRectFloats) {
    const float* x = b.rects().data() + r;
    const bool box = (r % per_layout) / kRectFloats < size_t(kNumBoxes);
    const bool absent = std::all_of(x, x + kRectFloats, [](float v) { return v == 0; });
    if ((box || !absent) && (x[2] <= 0 || x[3] <= 0))
      return "a rectangle has a non-positive half extent";
  }
  for (size_t k = 0; k < n; ++k) {
    if (b.action()[k] < 0 || b.action()[k] >= num_actions)
      return "action " + std::to_string(b.action()[k]) + " is not in [0, " +
             std::to_string(num_actions) + ")";
    if (b.terminal()[k] > 1)
      return "terminal flag " + std::to_string(b.terminal()[k]) + " is not 0 or 1";
    if (b.layout()[k] >= layouts)
      return "layout index " + std::to_string(b.layout()[k]) + " is past the " +
             std::to_string(layouts) + " layouts sent";
  }
  return "";
}

std::string CheckEpisodeStats(const wire::EpisodeStats& e) {
  if (!std::isfinite(e.total_reward()) || std::fabs(e.total_reward()) > kRewardBound)
    return "total_reward is non-finite or out of range";
  if (!std::isfinite(e.epsilon()) || e.epsilon() < 0 || e.epsilon() > 1)
    return "epsilon is not in [0, 1]";
  if (e.agent_collisions() > 1000000 || e.object_collisions() > 1000000)
    return "collision counts are implausible";
  return "";
}

const char* LearnerStateName(wire::LearnerState s) {
  switch (s) {
    case wire::LEARNER_WARMUP:
      return "warmup";
    case wire::LEARNER_TRAINING:
      return "training";
    case wire::LEARNER_FINISHED:
      return "finished";
    case wire::LEARNER_STOPPING:
      return "stopping";
  }
  return "unknown";
}

std::string CheckLearnerStatus(const wire::LearnerStatus& s) {
  if (uint32_t(s.state()) > uint32_t(wire::LEARNER_STOPPING))
    return "state " + std::to_string(uint32_t(s.state())) + " is unknown";
  for (double v : {s.inserts_per_second(), s.updates_per_second(), s.samples_per_insert(),
                   s.policy_lag_mean(), s.mean_reward(), s.achievement_rate(), s.wall_seconds(),
                   s.learn_cpu_seconds(), s.thread_cpu_seconds()})
    if (!std::isfinite(v)) return "a rate or average is non-finite";
  if (s.learn_cpu_seconds() < 0 || s.thread_cpu_seconds() < 0) return "a CPU time is negative";
  for (double v : s.eval_metrics())
    if (!std::isfinite(v)) return "an evaluation metric is non-finite";
  return "";
}

std::array<uint8_t, 32> WeightsChecksum(const wire::Weights& w) {
  Sha256Hasher h;
  uint8_t v[8];
  for (int k = 0; k < 8; ++k) v[k] = uint8_t(w.version() >> (8 * k));
  h.Update(v, sizeof v);
  h.Update(w.layer_sizes().data(), w.layer_sizes().size() * sizeof(uint32_t));
  h.Update(w.params().data(), w.params().size() * sizeof(float));
  return h.Final();
}

std::string CheckWeights(const wire::Weights& w, const std::vector<int>& expected) {
  const auto& sizes = w.layer_sizes();
  bool same = sizes.size() == expected.size();
  for (size_t k = 0; same && k < sizes.size(); ++k) same = int64_t(sizes[k]) == expected[k];
  if (!same) {
    std::vector<int64_t> got(sizes.begin(), sizes.end());
    return "layer sizes " + (got.empty() ? std::string("(none)") : Join(got)) + " are not " +
           Join(std::vector<int64_t>(expected.begin(), expected.end()));
  }
  size_t params = 0;
  for (size_t k = 0; k + 1 < expected.size(); ++k)
    params += size_t(expected[k]) * size_t(expected[k + 1]) + size_t(expected[k + 1]);
  if (w.params().size() != params) return Count("params", w.params().size(), params);
  for (float x : w.params())
    if (!std::isfinite(x)) return "params hold a non-finite value";
  if (WeightsChecksum(w) != w.checksum()) return "checksum does not match the parameters";
  return "";
}

void WeightsFromMlp(const nn::Mlp& net, uint64_t version, uint64_t updates, wire::Weights* out) {
  out->version(version);
  out->learner_updates(updates);
  out->layer_sizes().assign(net.sizes().begin(), net.sizes().end());
  out->params() = net.FlattenParams();
  out->checksum(WeightsChecksum(*out));
}

void MlpFromWeights(const wire::Weights& w, nn::Mlp* net) {
  net->UnflattenParams(std::span<const float>(w.params().data(), w.params().size()));
}

void AppendRects(const Obb* rects, int n, std::vector<float>* out) {
  for (int k = 0; k < n; ++k) {
    const Obb& r = rects[k];
    out->insert(out->end(), {r.center.x, r.center.y, r.half.x, r.half.y, r.angle});
  }
}

Obb RectAt(const std::vector<float>& rects, size_t index) {
  const float* f = &rects[index * kRectFloats];
  Obb r;
  r.center = {f[0], f[1]};
  r.half = {f[2], f[3]};
  r.angle = f[4];
  return r;
}

}  // namespace ddq
