// Pins the synchronous trainer's output for one seed: a hash of its training curve, its
// evaluation points and its final networks. The expected values were recorded before the
// libraries were split by concern, so a refactor that changes any figure of a
// training run, by even one bit, fails here.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>

#include "learner/trainer.h"

namespace ddq {
namespace {

struct Fnv {
  uint64_t h = 0xCBF29CE484222325ull;
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001B3ull;
  }
  template <class T>
  void Value(const T& v) {
    Bytes(&v, sizeof(v));
  }
  void Floats(const std::vector<float>& v) { Bytes(v.data(), v.size() * sizeof(float)); }
};

DdqConfig PinConfig() {
  return LoadConfig(
      "", {"run.seed=11", "run.arenas=4", "learner.learning_starts=500",
           "learner.model_warmup_updates=20", "learner.planning_steps=2",
           "learner.epsilon_decay_episodes=40", "train.eval_interval=16", "train.eval_episodes=4",
           "train.checkpoint_interval=0", "train.episodes=48",
           // The paper's step-by-step planning loop, which the pinned values were recorded with.
           "learner.batched_planning=false", "learner.planning_thread=false"});
}

// The expected hashes depend on the build: Eigen picks its kernels by instruction set
// (-march=native), and the sanitizer build (-O2 with ASan and UBSan) rounds differently from
// the -O3 Release build. Each pair was recorded from a build of the code before the split
// (3f2c496); a build with no recorded pair prints its hashes and skips.
struct Pinned {
  bool known;
  uint64_t curve, weights;
};
#if defined(__clang__)
[[maybe_unused]] constexpr bool kClang = true;
#else
[[maybe_unused]] constexpr bool kClang = false;
#endif
#if defined(DDQ_ASAN)
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif
#if defined(__x86_64__) && defined(__AVX512F__)
// AMD EPYC with AVX-512, recorded from the Release build of 94f12e7 (before the planning thread);
// no sanitizer pair recorded on it yet.
constexpr Pinned kPinned = kSanitizerBuild
                               ? Pinned{false, 0, 0}
                               : Pinned{true, 0x506a40176ffea163ull, 0x29457d9a37e1b983ull};
#elif defined(__x86_64__) && defined(__AVX2__) && defined(__FMA__)
// AMD EPYC, AVX2 + FMA; the sanitizer pair is GCC's (the clang sanitizer tree has none yet).
constexpr Pinned kPinned = kSanitizerBuild
                               ? Pinned{!kClang, 0xb2e201b96d398ee2ull, 0x9df8d3337a09ec40ull}
                               : Pinned{true, 0x092147b0d873e93dull, 0x637054a98f1e3137ull};
#else
constexpr Pinned kPinned = {false, 0, 0};
#endif

TEST(TrainerPin, CurveAndFinalWeightsForOneSeedAreUnchanged) {
  SyncTrainer t(PinConfig(), "");
  t.Run(nullptr, nullptr);
  Fnv curve;
  for (const EpisodeRecord& e : t.history()) {
    curve.Value(e.episode), curve.Value(e.total_reward), curve.Value(e.achieved);
    curve.Value(e.agent_collisions), curve.Value(e.object_collisions);
  }
  ASSERT_EQ(t.evals().size(), 3u);
  for (const EvalPoint& p : t.evals()) {
    curve.Value(p.episode), curve.Value(p.metrics.achievement_rate);
    curve.Value(p.metrics.agent_collisions), curve.Value(p.metrics.object_collisions);
    curve.Value(p.metrics.mean_reward), curve.Value(p.metrics.mean_final_distance);
  }
  Fnv weights;
  weights.Floats(t.agent().q().q().FlattenParams());
  weights.Floats(t.agent().q().target().FlattenParams());
  weights.Floats(t.agent().model()->transition().FlattenParams());
  weights.Floats(t.agent().model()->reward().FlattenParams());
  ASSERT_EQ(t.history().size(), 48u);
  std::printf("curve hash 0x%016llx, weights hash 0x%016llx\n", (unsigned long long)curve.h,
              (unsigned long long)weights.h);
  if (!kPinned.known) GTEST_SKIP() << "no pinned hashes for this instruction set";
  EXPECT_EQ(curve.h, kPinned.curve);
  EXPECT_EQ(weights.h, kPinned.weights);
}

}  // namespace
}  // namespace ddq
