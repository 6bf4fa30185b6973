#include "core/nn/adam.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace ddq {
namespace {

constexpr float kStateVersion = 1;
constexpr int kHeaderSize = 5;  // version + four 16-bit chunks of t

// Applies one Adam update to a parameter block p with gradient g and moments m, v, n values.
// alpha = lr sqrt(1 - b2^t) / (1 - b1^t) and eps_hat = eps sqrt(1 - b2^t) fold both bias
// corrections into two scalars (Kingma & Ba, end of §2): alpha m / (sqrt(v) + eps_hat) is
// algebraically lr m_hat / (sqrt(v_hat) + eps), with two fewer operations per parameter.
//
// Moments that decay below the smallest normal float are set to 0: a parameter whose gradient
// stays 0 (an input feature that is always 0, a dead ReLU unit) has m shrink by b1 and v by b2
// every step, and once they are subnormal every step through them costs a microcode assist per
// vector (measured: the whole Q update at two thirds of its speed). Their contribution to the
// step, below alpha 1.2e-38 / eps_hat, is far under the rounding of any parameter.
//
// Eigen array expressions rather than a plain loop: without -fno-math-errno the compiler does
// not vectorise a loop that calls std::sqrt (5x slower here).
void AdamUpdate(float* p_data, const float* g_data, float* m_data, float* v_data, Eigen::Index n,
                float b1, float b2, float alpha, float eps_hat) {
  constexpr float kMinNormal = std::numeric_limits<float>::min();
  Eigen::Map<Eigen::ArrayXf> p(p_data, n), m(m_data, n), v(v_data, n);
  const Eigen::Map<const Eigen::ArrayXf> g(g_data, n);
  m = b1 * m + (1 - b1) * g;
  m = (m.abs() < kMinNormal).select(0.0f, m);
  v = b2 * v + (1 - b2) * g.square();
  v = (v < kMinNormal).select(0.0f, v);
  p -= alpha * m / (v.sqrt() + eps_hat);
}

}  // namespace

Adam::Adam(const nn::Mlp& net, const AdamDef& def) : sizes_(net.sizes()) {
  if (net.layers().empty()) throw std::invalid_argument("Adam: the network has no layers");
  if (!(def.learning_rate >= 0)) throw std::invalid_argument("Adam: learning_rate must be >= 0");
  if (!(def.beta1 >= 0 && def.beta1 < 1) || !(def.beta2 >= 0 && def.beta2 < 1)) {
    throw std::invalid_argument("Adam: beta1 and beta2 must be in [0, 1)");
  }
  // epsilon = 0 would turn a parameter whose gradient has always been 0 into 0 / 0 = NaN.
  if (!(def.epsilon > 0)) throw std::invalid_argument("Adam: epsilon must be > 0");
  def_ = def;
  num_params_ = net.NumParams();
  moments_.resize(net.layers().size());
  for (size_t l = 0; l < moments_.size(); ++l) {
    const nn::Linear& layer = net.layers()[l];
    moments_[l].m_w.resize(layer.out(), layer.in());
    moments_[l].v_w.resize(layer.out(), layer.in());
    moments_[l].m_b.resize(layer.out());
    moments_[l].v_b.resize(layer.out());
  }
  Reset();
}

void Adam::set_learning_rate(double lr) {
  if (!(lr >= 0)) throw std::invalid_argument("Adam: learning_rate must be >= 0");
  def_.learning_rate = lr;
}

void Adam::Reset() {
  t_ = 0;
  for (auto& m : moments_) {
    m.m_w.setZero();
    m.v_w.setZero();
    m.m_b.setZero();
    m.v_b.setZero();
  }
}

void Adam::Step(nn::Mlp& net) {
  if (net.sizes() != sizes_) {
    throw std::invalid_argument(
        "Adam::Step: the network's shape is not the one Adam was built for");
  }
  ++t_;
  // Bias corrections in double: b2^t stays accurate for t in the millions.
  const double c1 = 1 - std::pow(def_.beta1, double(t_));
  const double sqrt_c2 = std::sqrt(1 - std::pow(def_.beta2, double(t_)));
  const float alpha = float(def_.learning_rate * sqrt_c2 / c1);
  const float eps_hat = float(def_.epsilon * sqrt_c2);
  const float b1 = float(def_.beta1), b2 = float(def_.beta2);
  for (size_t l = 0; l < moments_.size(); ++l) {
    nn::Linear& layer = net.layers()[l];
    AdamMoments& s = moments_[l];
    AdamUpdate(layer.w.data(), layer.dw.data(), s.m_w.data(), s.v_w.data(), layer.w.size(), b1, b2,
               alpha, eps_hat);
    AdamUpdate(layer.b.data(), layer.db.data(), s.m_b.data(), s.v_b.data(), layer.b.size(), b1, b2,
               alpha, eps_hat);
  }
}

size_t Adam::StateSize() const { return kHeaderSize + 2 * size_t(num_params_); }

std::vector<float> Adam::ExportState() const {
  std::vector<float> state;
  state.reserve(StateSize());
  state.push_back(kStateVersion);
  for (int k = 0; k < 4; ++k) state.push_back(float((t_ >> (16 * k)) & 0xFFFF));
  for (const auto& s : moments_) {
    state.insert(state.end(), s.m_w.data(), s.m_w.data() + s.m_w.size());
    state.insert(state.end(), s.m_b.data(), s.m_b.data() + s.m_b.size());
  }
  for (const auto& s : moments_) {
    state.insert(state.end(), s.v_w.data(), s.v_w.data() + s.v_w.size());
    state.insert(state.end(), s.v_b.data(), s.v_b.data() + s.v_b.size());
  }
  return state;
}

void Adam::ImportState(const std::vector<float>& state) {
  if (state.size() != StateSize()) {
    throw std::runtime_error("Adam::ImportState: expected " + std::to_string(StateSize()) +
                             " floats (a network with " + std::to_string(num_params_) +
                             " parameters), got " + std::to_string(state.size()));
  }
  if (state[0] != kStateVersion) {
    throw std::runtime_error("Adam::ImportState: unknown state format version " +
                             std::to_string(state[0]));
  }
  // Validate everything before changing anything.
  uint64_t t = 0;
  for (int k = 0; k < 4; ++k) {
    const float chunk = state[1 + k];
    if (!(chunk >= 0 && chunk <= 65535 && chunk == std::floor(chunk))) {
      throw std::runtime_error("Adam::ImportState: corrupt step count");
    }
    t |= uint64_t(chunk) << (16 * k);
  }
  const float* m = state.data() + kHeaderSize;
  const float* v = m + num_params_;
  for (int i = 0; i < num_params_; ++i) {
    if (!std::isfinite(m[i]) || !std::isfinite(v[i]) || v[i] < 0) {
      throw std::runtime_error(
          "Adam::ImportState: non-finite moment or negative second moment "
          "at parameter " +
          std::to_string(i));
    }
  }
  t_ = t;
  for (auto& s : moments_) {
    std::copy_n(m, s.m_w.size(), s.m_w.data());
    m += s.m_w.size();
    std::copy_n(m, s.m_b.size(), s.m_b.data());
    m += s.m_b.size();
  }
  for (auto& s : moments_) {
    std::copy_n(v, s.v_w.size(), s.v_w.data());
    v += s.v_w.size();
    std::copy_n(v, s.v_b.size(), s.v_b.data());
    v += s.v_b.size();
  }
}

}  // namespace ddq
