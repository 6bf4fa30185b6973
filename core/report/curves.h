// A training run's curves and pictures, written as a run goes and at its end: the reward curve
// and evaluation points as CSV, and the greedy policy's trajectory on a fixed layout.
#pragma once

#include <string>
#include <vector>

#include "core/config/run_config.h"
#include "core/nn/nn.h"
#include "core/sim/evaluate.h"

namespace ddq {

// The moving average of the episodes' total reward over the last `window` episodes.
std::vector<double> MovingAverage(const std::vector<EpisodeRecord>& history, int window);

// curve.png: the moving averages of reward (above) and of formation achievement (below) against
// episodes, each with the evaluation points; replaced atomically. Nothing when there is no
// episode and no evaluation yet.
void WriteTrainingCurvePng(const std::vector<EpisodeRecord>& history,
                           const std::vector<EvalPoint>& evals, int window,
                           const std::string& path);

// The greedy policy `q` on the fixed layout of evaluation seed 0, as a PNG (paper Fig. 14-20).
void RenderPolicyTrajectory(const DdqConfig& cfg, const nn::Mlp& q, const std::string& label,
                            const std::string& path);
// dir/curve.csv (reward per episode, raw and moving average) and dir/eval.csv (eval points).
void WriteRunCurves(const std::vector<EpisodeRecord>& history, const std::vector<EvalPoint>& evals,
                    int window, const std::string& dir);

}  // namespace ddq
