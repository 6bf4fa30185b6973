#include "learner/service/evaluator.h"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "core/io/snapshot_io.h"
#include "core/sim/greedy_controller.h"
#include "core/sim/suite.h"

namespace ddq {

Evaluator::Evaluator(const DdqConfig& cfg, std::string out_dir)
    : cfg_(cfg),
      suite_(EvalSuiteOf(cfg.arena, cfg.train.eval_suite)),
      out_dir_(std::move(out_dir)) {}

EvalMetrics Evaluator::Measure(const nn::Mlp& q, int episodes) const {
  return EvaluateGreedyFor(cfg_.arena, suite_, q, episodes);
}

const EvalPoint& Evaluator::Run(const nn::Mlp& q, uint64_t episode, double wall_seconds,
                                const std::function<pb::Snapshot(const EvalMetrics*)>& snapshot,
                                const std::function<void(const std::string&)>& written) {
  const EvalMetrics m = Measure(q, cfg_.train.eval_episodes);
  points_.push_back({episode, m, wall_seconds});
  spdlog::info(
      "learner: eval at episode {}: achievement {:.2f}, collisions {:.2f}/{:.2f}, reward {:.1f}",
      episode, m.achievement_rate, m.agent_collisions, m.object_collisions, m.mean_reward);
  const pb::Snapshot snap = snapshot(&m);
  std::filesystem::create_directories(out_dir_ + "/snapshots");
  const std::string path = fmt::format("{}/snapshots/episode-{:09d}.ddq", out_dir_, episode);
  WriteSnapshot(path, snap);
  if (BestEvalIndex(points_) == int(points_.size()) - 1)
    WriteSnapshot(out_dir_ + "/best.ddq", snap);
  if (written) written(path);
  return points_.back();
}

}  // namespace ddq
