// Adam (Kingma & Ba 2015) for one nn::Mlp: bias-corrected first and second moments per
// parameter, stepped from the gradients the Mlp has accumulated.
#pragma once

#include <cstdint>
#include <vector>

#include "core/nn/nn.h"  // and Eigen, included there behind the GCC 12 warning workaround

namespace ddq {

struct AdamDef {
  double learning_rate =
      0.01;               // step size; the paper's best (docs/LEARNING.md), studied 0.001 .. 0.08
  double beta1 = 0.9;     // first-moment decay per step
  double beta2 = 0.999;   // second-moment decay per step
  double epsilon = 1e-8;  // added to sqrt(v_hat): keeps the step finite where v_hat ~ 0
};

// One layer's moments, shaped like its parameters.
struct AdamMoments {
  Eigen::MatrixXf m_w, v_w;  // (out, in)
  Eigen::VectorXf m_b, v_b;  // (out)
};

class Adam {
 public:
  // Bound to `net`'s layer shapes (the values of its parameters do not matter). Moments start at
  // zero, steps() at 0. Throws std::invalid_argument on hyperparameters outside their range
  // (learning_rate >= 0, beta in [0, 1), epsilon > 0).
  Adam(const nn::Mlp& net, const AdamDef& def = {});

  // One update from net's accumulated gradients (it does not zero them):
  //   t += 1; m = b1 m + (1 - b1) g; v = b2 v + (1 - b2) g^2;
  //   p -= lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps).
  // Throws std::invalid_argument if net's shape is not the one Adam was built for.
  void Step(nn::Mlp& net);

  uint64_t steps() const { return t_; }
  const AdamDef& def() const { return def_; }
  double learning_rate() const { return def_.learning_rate; }
  void set_learning_rate(double lr);
  const std::vector<AdamMoments>& moments() const { return moments_; }
  // Back to zero moments and steps() == 0.
  void Reset();

  // Checkpoint state as floats: {format version, t as four 16-bit chunks (low first, each
  // exact in a float), every layer's m in the Mlp flatten order (w column-major, then b), then
  // every layer's v in the same order}. StateSize() = 5 + 2 * NumParams(). Hyperparameters are
  // not included (they belong to the config).
  std::vector<float> ExportState() const;
  // Throws std::runtime_error, leaving the state unchanged, if the vector has the wrong size
  // (another network's state), a different format version, or corrupt values.
  void ImportState(const std::vector<float>& state);
  size_t StateSize() const;

 private:
  AdamDef def_;
  std::vector<int> sizes_;  // the bound Mlp's layer sizes
  int num_params_ = 0;
  uint64_t t_ = 0;
  std::vector<AdamMoments> moments_;
};

}  // namespace ddq
