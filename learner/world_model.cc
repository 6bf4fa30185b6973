#include "learner/world_model.h"

#include <algorithm>
#include <cmath>

#include "core/observation/observation.h"
#include "core/task/reward.h"

namespace ddq {
namespace {

using namespace obs;                // kP, kV, kG, kR, kL: the observation's named offsets
constexpr int kStructuredDims = 8;  // dP(2), dV(2), dR(4)

std::vector<int> Hidden(const LearnerDef& d, int in, int out) {
  std::vector<int> sizes = {in};
  for (int l = 0; l < d.model_layers; ++l) sizes.push_back(d.model_hidden);
  sizes.push_back(out);
  return sizes;
}

int Dims(const LearnerDef& d) {
  return d.model == WorldModelKind::kStructured ? kStructuredDims : kObsDim;
}

float StandardNormal(Rng& rng) {
  const double u1 = std::max(rng.Uniform(), 1e-12), u2 = rng.Uniform();
  return float(std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
}

}  // namespace

std::vector<int> TransitionNetworkSizes(const LearnerDef& d, int num_actions) {
  return Hidden(d, kObsDim + num_actions, 2 * Dims(d));
}
std::vector<int> RewardNetworkSizes(const LearnerDef& d, int num_actions) {
  return Hidden(d, kObsDim + num_actions, 1);
}

WorldModel::WorldModel(const ArenaDef& arena, const LearnerDef& def, Rng& init_rng)
    : arena_(arena),
      def_(def),
      structured_(def.model == WorldModelKind::kStructured),
      num_actions_(arena.NumActions()),
      dims_(Dims(def)),
      transition_(TransitionNetworkSizes(def, arena.NumActions()), init_rng),
      reward_(RewardNetworkSizes(def, arena.NumActions()), init_rng),
      transition_opt_(transition_, AdamDef{def.model_learning_rate}),
      reward_opt_(reward_, AdamDef{def.model_learning_rate}) {}

void WorldModel::Inputs(const float* obs, const int* actions, int n, Eigen::MatrixXf* x) const {
  // x: (kObsDim + |A|, n) = [observation; one-hot action].
  x->resize(kObsDim + num_actions_, n);
  for (int j = 0; j < n; ++j) {
    auto col = x->col(j);
    col.head(kObsDim) = Eigen::Map<const Eigen::VectorXf>(obs + size_t(j) * kObsDim, kObsDim);
    col.tail(num_actions_).setZero();
    col(kObsDim + actions[j]) = 1.0f;
  }
}

void WorldModel::Targets(const Batch& b, Eigen::MatrixXf* delta, Eigen::MatrixXf* reward) const {
  const int n = b.size();
  delta->resize(dims_, n);
  reward->resize(1, n);
  for (int j = 0; j < n; ++j) {
    const float* s = &b.obs[size_t(j) * kObsDim];
    const float* s2 = &b.next_obs[size_t(j) * kObsDim];
    if (structured_) {
      for (int k = 0; k < 4; ++k) (*delta)(k, j) = s2[kP + k] - s[kP + k];  // dP, dV
      for (int k = 0; k < 4; ++k) (*delta)(4 + k, j) = s2[kR + k] - s[kR + k];
      // Only the part of the reward the next observation does not determine: collisions.
      (*reward)(0, j) = b.reward[j] - StateRewardFromObs(arena_, s2);
    } else {
      for (int k = 0; k < kObsDim; ++k) (*delta)(k, j) = s2[k] - s[k];
      (*reward)(0, j) = b.reward[j];
    }
  }
}

ModelLoss WorldModel::Update(const Batch& b) {
  const int n = b.size();
  Inputs(b.obs.data(), b.action.data(), n, &x_);
  Targets(b, &delta_, &rtarget_);
  ModelLoss loss;
  // Transition net: Gaussian NLL of the observed change under (mean, log_std) heads.
  const Eigen::MatrixXf& out = transition_.Forward(x_);
  mean_ = out.topRows(dims_);
  log_std_ = out.bottomRows(dims_);
  loss.transition_nll = nn::GaussianNllLoss(mean_, log_std_, delta_, float(def_.min_log_std),
                                            float(def_.max_log_std), &dmean_, &dlog_std_);
  grad_.resize(2 * dims_, n);
  grad_.topRows(dims_) = dmean_;
  grad_.bottomRows(dims_) = dlog_std_;
  transition_.ZeroGrad();
  transition_.Backward(grad_);
  // Reward net: MSE. (Its pass does not read the transition net, so both gradients are ready
  // before either step, for one all-reduce in a group.)
  const Eigen::MatrixXf& r = reward_.Forward(x_);
  loss.reward_mse = nn::MseLoss(r, rtarget_, &rgrad_);
  reward_.ZeroGrad();
  reward_.Backward(rgrad_);
  if (group_ && group_->size() > 1) {
    const size_t nt = size_t(transition_.NumParams()), nr = size_t(reward_.NumParams());
    grads_.resize(nt + nr + 2);
    transition_.FlattenGrads(std::span<float>(grads_.data(), nt));
    reward_.FlattenGrads(std::span<float>(grads_.data() + nt, nr));
    grads_[nt + nr] = loss.transition_nll;
    grads_[nt + nr + 1] = loss.reward_mse;
    group_->Average(grads_);
    transition_.UnflattenGrads(std::span<const float>(grads_.data(), nt));
    reward_.UnflattenGrads(std::span<const float>(grads_.data() + nt, nr));
    loss.transition_nll = grads_[nt + nr];
    loss.reward_mse = grads_[nt + nr + 1];
  }
  nn::ClipGradNorm(transition_, float(def_.grad_clip));
  transition_opt_.Step(transition_);
  nn::ClipGradNorm(reward_, float(def_.grad_clip));
  reward_opt_.Step(reward_);
  ++updates_;
  return loss;
}

void WorldModel::Predict(const float* obs, const int* actions, const StaticRectSet* rects, int n,
                         Rng& rng, float* next_obs, float* reward) {
  thread_local Eigen::MatrixXf x, out, rout;
  Inputs(obs, actions, n, &x);
  transition_.Infer(x, &out);
  reward_.Infer(x, &rout);
  const float lo = float(def_.min_log_std), hi = float(def_.max_log_std);
  const float scale = float(arena_.position_scale);
  const float half_w = float(arena_.field_width) / 2, half_h = float(arena_.field_height) / 2;
  const float r = float(arena_.robot_diameter) / 2;
  float delta[kObsDim];
  for (int j = 0; j < n; ++j) {
    for (int k = 0; k < dims_; ++k) {
      delta[k] = out(k, j);
      if (def_.model_sample)
        delta[k] += std::exp(std::clamp(out(dims_ + k, j), lo, hi)) * StandardNormal(rng);
    }
    const float* s = obs + size_t(j) * kObsDim;
    float* s2 = next_obs + size_t(j) * kObsDim;
    if (structured_) {
      // Own position, kept inside the field; the targets move by minus the robot's motion.
      float px = std::clamp(s[kP] + delta[0], (r - half_w) / scale, (half_w - r) / scale);
      float py = std::clamp(s[kP + 1] + delta[1], (r - half_h) / scale, (half_h - r) / scale);
      const float dpx = px - s[kP], dpy = py - s[kP + 1];
      s2[kP] = px, s2[kP + 1] = py;
      // Velocity, at most max_speed (normalised: 1).
      float vx = s[kV] + delta[2], vy = s[kV + 1] + delta[3];
      const float speed = std::sqrt(vx * vx + vy * vy);
      if (speed > 1.0f) vx /= speed, vy /= speed;
      s2[kV] = vx, s2[kV + 1] = vy;
      for (int t = 0; t < kNumTargets; ++t)
        s2[kG + 2 * t] = s[kG + 2 * t] - dpx, s2[kG + 2 * t + 1] = s[kG + 2 * t + 1] - dpy;
      for (int k = 0; k < 4; ++k) s2[kR + k] = s[kR + k] + delta[4 + k];
      // Lidar from the known static layout at the new absolute position.
      LidarScan(arena_, rects[j], {px * scale + half_w, py * scale + half_h}, s2 + kL);
      if (arena_.target_order == TargetOrder::kAssigned) PutAssignedTargetFirst(s2);
      // State part computed, collision part learned (never a bonus).
      reward[j] = StateRewardFromObs(arena_, s2) + std::min(rout(0, j), 0.0f);
    } else {
      for (int k = 0; k < kObsDim; ++k) s2[k] = s[k] + delta[k];
      for (int k = kL; k < kObsDim; ++k) s2[k] = std::clamp(s2[k], 0.0f, 1.0f);
      reward[j] = rout(0, j);
    }
  }
}

}  // namespace ddq
