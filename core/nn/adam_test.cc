// Tests for Adam: it minimises, its first step is lr * sign(g) (the bias correction at work), and
// an exported state resumes bit for bit. Also a smoke test of the GEMM yardstick.
#include "core/nn/adam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/nn/gemm.h"
#include "core/nn/nn.h"

namespace ddq {
namespace {

using Eigen::MatrixXf;

MatrixXf RandomMatrix(int rows, int cols, Rng& rng, double lo = -1, double hi = 1) {
  MatrixXf m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = float(rng.Uniform(lo, hi));
  return m;
}

// Sets every gradient of net to its distance from `goal`, the gradient of
// 0.5 * |p - goal|^2, and returns that loss.
double QuadraticGrad(nn::Mlp& net, const std::vector<float>& goal) {
  const std::vector<float> p = net.FlattenParams();
  std::vector<float> g(p.size());
  double loss = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    g[i] = p[i] - goal[i];
    loss += 0.5 * double(g[i]) * g[i];
  }
  // Write g into dw/db through the flatten order.
  size_t k = 0;
  for (auto& layer : net.layers()) {
    for (Eigen::Index i = 0; i < layer.dw.size(); ++i) layer.dw.data()[i] = g[k++];
    for (Eigen::Index i = 0; i < layer.db.size(); ++i) layer.db.data()[i] = g[k++];
  }
  return loss;
}

TEST(AdamTest, MinimisesAQuadratic) {
  Rng rng(1);
  nn::Mlp net({4, 3}, rng);
  std::vector<float> goal(net.NumParams());
  for (float& x : goal) x = float(rng.Uniform(-2, 2));
  Adam adam(net, {.learning_rate = 0.05});
  const double initial = QuadraticGrad(net, goal);
  adam.Step(net);
  for (int step = 1; step < 2000; ++step) {
    QuadraticGrad(net, goal);
    adam.Step(net);
  }
  const double loss = QuadraticGrad(net, goal);
  EXPECT_EQ(adam.steps(), 2000u);
  EXPECT_LT(loss, 1e-4 * initial) << "initial " << initial << ", final " << loss;
}

TEST(AdamTest, FitsATinyRegression) {
  // y = sin(2 x0) + 0.5 x1^2 - x0 x1 on [-1, 1]^2: needs the hidden layer.
  Rng rng(2);
  const int n = 128;
  const MatrixXf x = RandomMatrix(2, n, rng);
  MatrixXf y(1, n);
  for (int j = 0; j < n; ++j) {
    y(0, j) = std::sin(2 * x(0, j)) + 0.5f * x(1, j) * x(1, j) - x(0, j) * x(1, j);
  }
  nn::Mlp net({2, 32, 32, 1}, rng);
  Adam adam(net, {.learning_rate = 0.01});
  MatrixXf grad;
  const float initial = nn::MseLoss(net.Forward(x), y, nullptr);
  for (int step = 0; step < 1500; ++step) {
    net.ZeroGrad();
    nn::MseLoss(net.Forward(x), y, &grad);
    net.Backward(grad);
    adam.Step(net);
  }
  const float loss = nn::MseLoss(net.Forward(x), y, nullptr);
  EXPECT_LT(loss, 0.01f * initial) << "initial " << initial << ", final " << loss;
}

TEST(AdamTest, FirstStepIsLearningRateTimesSignOfGradient) {
  Rng rng(3);
  nn::Mlp net({3, 4, 2}, rng);
  for (auto& layer : net.layers()) {
    layer.dw = RandomMatrix(layer.out(), layer.in(), rng, -3, 3);
    layer.db = RandomMatrix(layer.out(), 1, rng, -3, 3);
  }
  net.layers()[1].db(0) = 0;         // a zero gradient does not move its parameter
  net.layers()[0].dw(1, 2) = 1e-3f;  // tiny, but far above epsilon: still a full step
  const std::vector<float> before = net.FlattenParams();
  const std::vector<float> g = net.FlattenGrads();
  const double lr = 0.04;
  Adam adam(net, {.learning_rate = lr});
  adam.Step(net);
  const std::vector<float> after = net.FlattenParams();
  for (size_t i = 0; i < g.size(); ++i) {
    const double sign = g[i] > 0 ? 1 : (g[i] < 0 ? -1 : 0);
    EXPECT_NEAR(after[i] - before[i], -lr * sign, 1e-5) << i;
  }
  EXPECT_EQ(adam.steps(), 1u);
}

TEST(AdamTest, MomentsOfAZeroGradientDecayToZeroNotToSubnormals) {
  // A parameter whose gradient turns 0 for good (an input that is always 0, a dead ReLU) has
  // its moments decay geometrically; they must end at exactly 0 without passing through the
  // subnormal floats, which cost a microcode assist per vector operation.
  Rng rng(9);
  nn::Mlp net({3, 2}, rng);
  Adam adam(net, {.learning_rate = 0.01, .beta1 = 0.5, .beta2 = 0.5});
  auto set_grad = [&](float g) {
    net.layers()[0].dw.setConstant(g);
    net.layers()[0].db.setConstant(-g);
  };
  set_grad(1e-3f);
  adam.Step(net);
  set_grad(0);
  std::vector<float> frozen;
  for (int step = 0; step < 400; ++step) {
    adam.Step(net);
    const std::vector<float> state = adam.ExportState();
    for (size_t i = 5; i < state.size(); ++i) {
      ASSERT_FALSE(std::fpclassify(state[i]) == FP_SUBNORMAL) << "step " << step << " at " << i;
    }
    if (frozen.empty() && state.back() == 0) frozen = net.FlattenParams();
  }
  const std::vector<float> state = adam.ExportState();
  for (size_t i = 5; i < state.size(); ++i) EXPECT_EQ(state[i], 0.0f) << i;
  // Once the moments are 0 the parameters stay put.
  ASSERT_FALSE(frozen.empty());
  EXPECT_EQ(net.FlattenParams(), frozen);
}

TEST(AdamTest, LearningRateCanChange) {
  Rng rng(4);
  nn::Mlp net({2, 2}, rng);
  Adam adam(net);
  EXPECT_DOUBLE_EQ(adam.learning_rate(), 0.01);
  adam.set_learning_rate(0.001);
  net.layers()[0].dw.setConstant(1);
  net.layers()[0].db.setConstant(-1);
  const std::vector<float> before = net.FlattenParams();
  adam.Step(net);
  const std::vector<float> after = net.FlattenParams();
  EXPECT_NEAR(after[0] - before[0], -0.001, 1e-6);
  EXPECT_NEAR(after.back() - before.back(), 0.001, 1e-6);
  EXPECT_THROW(adam.set_learning_rate(-1), std::invalid_argument);
}

TEST(AdamTest, ExportImportResumesIdentically) {
  Rng rng(5);
  nn::Mlp net({5, 6, 3}, rng);
  Adam adam(net, {.learning_rate = 0.02});
  std::vector<float> goal(net.NumParams());
  for (float& x : goal) x = float(rng.Uniform(-1, 1));
  for (int i = 0; i < 7; ++i) {
    QuadraticGrad(net, goal);
    adam.Step(net);
  }
  const std::vector<float> state = adam.ExportState();
  EXPECT_EQ(state.size(), adam.StateSize());
  EXPECT_EQ(state.size(), size_t(5 + 2 * net.NumParams()));

  // A fresh optimizer on a copy of the network, resumed from the state...
  nn::Mlp resumed_net = net;
  Adam resumed(resumed_net, {.learning_rate = 0.02});
  resumed.ImportState(state);
  EXPECT_EQ(resumed.steps(), 7u);
  EXPECT_EQ(resumed.ExportState(), state);
  // ...takes exactly the same steps as the original.
  for (int i = 0; i < 5; ++i) {
    QuadraticGrad(net, goal);
    adam.Step(net);
    QuadraticGrad(resumed_net, goal);
    resumed.Step(resumed_net);
    ASSERT_EQ(resumed_net.FlattenParams(), net.FlattenParams()) << "step " << i;
  }
  EXPECT_EQ(resumed.ExportState(), adam.ExportState());
  // A fresh optimizer without the state diverges (so the comparison above means something).
  nn::Mlp fresh_net = net;
  Adam fresh(fresh_net, {.learning_rate = 0.02});
  QuadraticGrad(fresh_net, goal);
  fresh.Step(fresh_net);
  QuadraticGrad(net, goal);
  adam.Step(net);
  EXPECT_NE(fresh_net.FlattenParams(), net.FlattenParams());
}

TEST(AdamTest, StepCountSurvivesBeyondFloatPrecision) {
  // t is stored as 16-bit chunks, so counts above 2^24 (where floats skip integers) round-trip.
  Rng rng(6);
  nn::Mlp net({2, 2}, rng);
  Adam adam(net);
  std::vector<float> state = adam.ExportState();
  const uint64_t t = (uint64_t(1) << 40) + (uint64_t(12345) << 16) + 3;
  state[1] = float(t & 0xFFFF);
  state[2] = float((t >> 16) & 0xFFFF);
  state[3] = float((t >> 32) & 0xFFFF);
  state[4] = float((t >> 48) & 0xFFFF);
  adam.ImportState(state);
  EXPECT_EQ(adam.steps(), t);
  EXPECT_EQ(adam.ExportState(), state);
}

TEST(AdamTest, ImportRejectsAMismatchedState) {
  Rng rng(7);
  nn::Mlp small({3, 4, 2}, rng), big({3, 8, 2}, rng);
  Adam a(small), b(big);
  b.Step(big);
  EXPECT_THROW(a.ImportState(b.ExportState()), std::runtime_error);
  EXPECT_THROW(a.ImportState({}), std::runtime_error);
  try {
    a.ImportState(b.ExportState());
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("expected"), std::string::npos) << e.what();
  }
  std::vector<float> state = a.ExportState();
  state[0] = 99;  // unknown version
  EXPECT_THROW(a.ImportState(state), std::runtime_error);
  state = a.ExportState();
  state.back() = -1;  // a negative second moment
  EXPECT_THROW(a.ImportState(state), std::runtime_error);
  state = a.ExportState();
  state[2] = 0.5f;  // not an integer step chunk
  EXPECT_THROW(a.ImportState(state), std::runtime_error);
  EXPECT_EQ(a.steps(), 0u);  // failed imports change nothing
}

TEST(AdamTest, StepRejectsAnotherNetwork) {
  Rng rng(8);
  nn::Mlp net({3, 4, 2}, rng), other({3, 5, 2}, rng);
  Adam adam(net);
  EXPECT_THROW(adam.Step(other), std::invalid_argument);
  EXPECT_THROW(Adam(net, {.beta1 = 1.0}), std::invalid_argument);
}

TEST(GemmTest, MeasuresAPositiveRate) {
  const double gflops = MeasureGemmGflops(64, 0.01);
  EXPECT_GT(gflops, 0.1);
  EXPECT_LT(gflops, 1e5);
  EXPECT_THROW(MeasureGemmGflops(0, 0.01), std::invalid_argument);
}

}  // namespace
}  // namespace ddq
