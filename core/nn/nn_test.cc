// Tests for core/nn: every backward pass and loss gradient against central finite differences
// (in double, so the tolerances are tight enough that a missing transpose or a factor of 2
// fails), the fast forward path against a slow loop, and the parameter plumbing.
#include "core/nn/nn.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <thread>
#include <vector>

namespace ddq::nn {
namespace {

using MatD = MatrixX<double>;
using VecD = VectorX<double>;

// Uniform in [lo, hi) from the project's deterministic Rng.
MatD RandomMatrix(int rows, int cols, Rng& rng, double lo = -1, double hi = 1) {
  MatD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = rng.Uniform(lo, hi);
  return m;
}

// Values with |v| in [0.2, 1): keeps ReLU inputs away from the kink.
MatD AwayFromZero(int rows, int cols, Rng& rng) {
  MatD m = RandomMatrix(rows, cols, rng, 0.2, 1.0);
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    if (rng.Uniform() < 0.5) m.data()[i] = -m.data()[i];
  }
  return m;
}

// Central difference of f with respect to *x, restoring *x afterwards.
double NumericDerivative(const std::function<double()>& f, double* x, double h = 1e-6) {
  const double saved = *x;
  *x = saved + h;
  const double up = f();
  *x = saved - h;
  const double down = f();
  *x = saved;
  return (up - down) / (2 * h);
}

// Analytic and numeric gradients agree to ~1e-6 relative (plus a small absolute floor). In
// double with h = 1e-6 the finite-difference error is ~1e-9, so any real mistake shows.
void ExpectClose(double analytic, double numeric, const std::string& what) {
  EXPECT_NEAR(analytic, numeric, 1e-7 + 1e-6 * std::abs(numeric)) << what;
}

// Checks d f / d m(i) == grad(i) for every element of m.
void CheckGradient(const std::function<double()>& f, MatD* m, const MatD& grad,
                   const std::string& what) {
  ASSERT_EQ(m->rows(), grad.rows()) << what;
  ASSERT_EQ(m->cols(), grad.cols()) << what;
  for (Eigen::Index i = 0; i < m->size(); ++i) {
    ExpectClose(grad.data()[i], NumericDerivative(f, m->data() + i),
                what + "[" + std::to_string(i) + "]");
  }
}

double Dot(const MatD& a, const MatD& b) { return a.cwiseProduct(b).sum(); }

// ---- Linear ----

TEST(LinearTest, ForwardMatchesLoop) {
  Rng rng(1);
  LinearT<double> layer(4, 3);
  layer.w = RandomMatrix(3, 4, rng);
  layer.b = RandomMatrix(3, 1, rng);
  const MatD x = RandomMatrix(4, 5, rng);
  MatD y;
  layer.Forward(x, &y);
  ASSERT_EQ(y.rows(), 3);
  ASSERT_EQ(y.cols(), 5);
  for (int j = 0; j < 5; ++j) {
    for (int o = 0; o < 3; ++o) {
      double s = layer.b(o);
      for (int i = 0; i < 4; ++i) s += layer.w(o, i) * x(i, j);
      EXPECT_NEAR(y(o, j), s, 1e-12);
    }
  }
}

TEST(LinearTest, BackwardMatchesFiniteDifferences) {
  Rng rng(2);
  const int in = 4, out = 3, batch = 5;
  LinearT<double> layer(in, out);
  layer.w = RandomMatrix(out, in, rng);
  layer.b = RandomMatrix(out, 1, rng);
  MatD x = RandomMatrix(in, batch, rng);
  const MatD r = RandomMatrix(out, batch, rng);  // L = sum(r .* y), so dL/dy = r
  MatD y;
  auto loss = [&] {
    layer.Forward(x, &y);
    return Dot(r, y);
  };
  MatD dx;
  layer.Backward(x, r, &dx);
  CheckGradient(loss, &layer.w, layer.dw, "dw");
  MatD b = layer.b;
  CheckGradient(
      [&] {
        layer.b = b;
        return loss();
      },
      &b, layer.db, "db");
  CheckGradient(loss, &x, dx, "dx");
}

TEST(LinearTest, BackwardAccumulatesAndZeroGradClears) {
  Rng rng(3);
  LinearT<double> layer(3, 2);
  layer.w = RandomMatrix(2, 3, rng);
  const MatD x = RandomMatrix(3, 4, rng);
  const MatD dy = RandomMatrix(2, 4, rng);
  layer.Backward(x, dy, nullptr);
  const MatD dw1 = layer.dw;
  const VecD db1 = layer.db;
  layer.Backward(x, dy, nullptr);
  EXPECT_TRUE(layer.dw.isApprox(2 * dw1));
  EXPECT_TRUE(layer.db.isApprox(2 * db1));
  EXPECT_TRUE(dw1.isApprox(dy * x.transpose()));
  layer.ZeroGrad();
  EXPECT_EQ(layer.dw.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(layer.db.cwiseAbs().maxCoeff(), 0.0);
}

TEST(LinearTest, RejectsBadShapes) {
  LinearT<double> layer(3, 2);
  MatD x(4, 2), y, dx;
  EXPECT_THROW(layer.Forward(x, &y), std::invalid_argument);
  MatD good_x(3, 2), dy(2, 3);
  EXPECT_THROW(layer.Backward(good_x, dy, &dx), std::invalid_argument);
}

// ---- ReLU ----

TEST(ReluTest, ForwardAndBackwardMatchFiniteDifferences) {
  Rng rng(4);
  MatD x = AwayFromZero(6, 5, rng);
  const MatD r = RandomMatrix(6, 5, rng);
  MatD y;
  auto loss = [&] {
    Relu(x, &y);
    return Dot(r, y);
  };
  loss();
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    EXPECT_EQ(y.data()[i], std::max(x.data()[i], 0.0));
  }
  MatD dx_from_output, dx_from_input;
  ReluBackward(y, r, &dx_from_output);
  ReluBackward(x, r, &dx_from_input);  // the input has the same sign pattern
  EXPECT_EQ(dx_from_output, dx_from_input);
  CheckGradient(loss, &x, dx_from_output, "relu dx");

  MatD in_place = r;
  ReluBackwardInPlace(y, &in_place);
  EXPECT_EQ(in_place, dx_from_output);
  MatD relu_in_place = x;
  ReluInPlace(&relu_in_place);
  EXPECT_EQ(relu_in_place, y);
}

// ---- Mlp ----

// Pre-activations of every hidden unit, to prove the finite differences stay off ReLU kinks.
double MinAbsHiddenPreactivation(const MlpT<double>& net, const MatD& x) {
  double min_abs = INFINITY;
  MatD h = x;
  const auto& layers = net.layers();
  for (size_t l = 0; l + 1 < layers.size(); ++l) {
    MatD pre = (layers[l].w * h).colwise() + layers[l].b;
    min_abs = std::min(min_abs, pre.cwiseAbs().minCoeff());
    h = pre.cwiseMax(0.0);
  }
  return min_abs;
}

TEST(MlpTest, BackwardMatchesFiniteDifferencesForEveryParameter) {
  Rng rng(5);
  MlpT<double> net({5, 8, 7, 3}, rng);
  for (auto& layer : net.layers()) layer.b = RandomMatrix(layer.out(), 1, rng, -0.5, 0.5);
  MatD x = RandomMatrix(5, 6, rng);
  const MatD r = RandomMatrix(3, 6, rng);
  ASSERT_GT(MinAbsHiddenPreactivation(net, x), 1e-4) << "pick another seed: input near a kink";

  net.ZeroGrad();
  net.Forward(x);
  MatD dx;
  net.Backward(r, &dx);
  const std::vector<double> grads = net.FlattenGrads();
  std::vector<double> params = net.FlattenParams();
  ASSERT_EQ(grads.size(), size_t(net.NumParams()));

  auto loss_at_params = [&] {
    net.UnflattenParams(params);
    return Dot(r, net.Forward(x));
  };
  for (size_t i = 0; i < params.size(); ++i) {
    ExpectClose(grads[i], NumericDerivative(loss_at_params, &params[i]),
                "param " + std::to_string(i));
  }
  net.UnflattenParams(params);
  CheckGradient([&] { return Dot(r, net.Forward(x)); }, &x, dx, "mlp dx");
}

TEST(MlpTest, BackwardAccumulatesAcrossCalls) {
  Rng rng(6);
  MlpT<double> net({4, 6, 2}, rng);
  const MatD x = RandomMatrix(4, 3, rng);
  const MatD dy = RandomMatrix(2, 3, rng);
  net.Forward(x);
  net.Backward(dy);
  const std::vector<double> once = net.FlattenGrads();
  net.Backward(dy);
  const std::vector<double> twice = net.FlattenGrads();
  for (size_t i = 0; i < once.size(); ++i) EXPECT_NEAR(twice[i], 2 * once[i], 1e-12);
  net.ZeroGrad();
  for (double g : net.FlattenGrads()) EXPECT_EQ(g, 0.0);
}

TEST(MlpTest, FloatGradientsMatchDouble) {
  // The float instantiation is the one training uses; it must agree with the checked double one.
  Rng rng_f(7), rng_d(7);
  Mlp net_f({30, 64, 9}, rng_f);
  MlpT<double> net_d({30, 64, 9}, rng_d);
  const std::vector<float> params = net_f.FlattenParams();
  net_d.UnflattenParams(std::vector<double>(params.begin(), params.end()));
  Rng data_rng(8);
  const MatD x = RandomMatrix(30, 64, data_rng);
  const MatD dy = RandomMatrix(9, 64, data_rng);
  net_f.Forward(x.cast<float>());
  net_f.Backward(dy.cast<float>());
  net_d.Forward(x);
  net_d.Backward(dy);
  const std::vector<float> gf = net_f.FlattenGrads();
  const std::vector<double> gd = net_d.FlattenGrads();
  ASSERT_EQ(gf.size(), gd.size());
  double max_abs = 0;
  for (double g : gd) max_abs = std::max(max_abs, std::abs(g));
  for (size_t i = 0; i < gf.size(); ++i) EXPECT_NEAR(gf[i], gd[i], 1e-4 * max_abs) << i;
}

// The slow reference: explicit loops in double.
MatD ReferenceForward(const Mlp& net, const Eigen::MatrixXf& x) {
  MatD h = x.cast<double>();
  const auto& layers = net.layers();
  for (size_t l = 0; l < layers.size(); ++l) {
    const auto& layer = layers[l];
    MatD out(layer.out(), h.cols());
    for (Eigen::Index j = 0; j < h.cols(); ++j) {
      for (int o = 0; o < layer.out(); ++o) {
        double s = layer.b(o);
        for (int i = 0; i < layer.in(); ++i) s += double(layer.w(o, i)) * h(i, j);
        out(o, j) = (l + 1 < layers.size()) ? std::max(s, 0.0) : s;
      }
    }
    h = out;
  }
  return h;
}

TEST(MlpTest, ForwardAndInferMatchReferenceLoop) {
  Rng rng(9);
  Mlp net({30, 64, 9}, rng);
  for (auto& layer : net.layers()) layer.b = RandomMatrix(layer.out(), 1, rng).cast<float>();
  for (int batch : {1, 7, 64}) {
    const Eigen::MatrixXf x = RandomMatrix(30, batch, rng).cast<float>();
    const MatD expected = ReferenceForward(net, x);
    const Eigen::MatrixXf& y = net.Forward(x);
    ASSERT_EQ(y.rows(), 9);
    ASSERT_EQ(y.cols(), batch);
    EXPECT_LT((y.cast<double>() - expected).cwiseAbs().maxCoeff(), 1e-4) << batch;
    Eigen::MatrixXf inferred;
    net.Infer(x, &inferred);
    EXPECT_LT((inferred - y).cwiseAbs().maxCoeff(), 1e-6) << batch;
  }
}

TEST(MlpTest, ForwardReusesBuffersForTheSameBatch) {
  Rng rng(10);
  Mlp net({30, 64, 9}, rng);
  const Eigen::MatrixXf x1 = RandomMatrix(30, 64, rng).cast<float>();
  const Eigen::MatrixXf x2 = RandomMatrix(30, 64, rng).cast<float>();
  const float* first = net.Forward(x1).data();
  EXPECT_EQ(net.Forward(x2).data(), first);
  EXPECT_LT((net.Forward(x2) - ReferenceForward(net, x2).cast<float>()).cwiseAbs().maxCoeff(),
            1e-4);
  // A different batch size still works (and re-allocates).
  const Eigen::MatrixXf x3 = RandomMatrix(30, 5, rng).cast<float>();
  EXPECT_EQ(net.Forward(x3).cols(), 5);
}

TEST(MlpTest, InferIsConstAndThreadSafe) {
  Rng rng(11);
  Mlp net({30, 64, 9}, rng);
  const Eigen::MatrixXf x = RandomMatrix(30, 16, rng).cast<float>();
  const Eigen::MatrixXf expected = net.Forward(x);
  const Mlp& frozen = net;
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      Eigen::MatrixXf y;
      for (int i = 0; i < 200; ++i) {
        frozen.Infer(x, &y);
        if ((y - expected).cwiseAbs().maxCoeff() > 1e-6f) ++mismatches[t];
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int m : mismatches) EXPECT_EQ(m, 0);
}

TEST(MlpTest, InferMayWriteOverItsInput) {
  Rng rng(12);
  for (const std::vector<int>& sizes : {std::vector<int>{4, 4}, std::vector<int>{4, 6, 4}}) {
    Mlp net(sizes, rng);
    for (auto& layer : net.layers()) layer.b = RandomMatrix(layer.out(), 1, rng).cast<float>();
    Eigen::MatrixXf x = RandomMatrix(4, 3, rng).cast<float>();
    const Eigen::MatrixXf expected = net.Forward(x);
    net.Infer(x, &x);
    EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-6f) << sizes.size();
  }
}

TEST(MlpTest, InferAlternatesBetweenNetworksAndBatchSizes) {
  // The thread-local scratch is shared by every Mlp in a thread; interleaving must not mix them.
  Rng rng(25);
  Mlp q({30, 64, 9}, rng), model({31, 128, 128, 60}, rng);
  const Eigen::MatrixXf xq = RandomMatrix(30, 64, rng).cast<float>();
  const Eigen::MatrixXf xm = RandomMatrix(31, 3, rng).cast<float>();
  const MatD want_q = ReferenceForward(q, xq), want_m = ReferenceForward(model, xm);
  Eigen::MatrixXf yq, ym;
  for (int i = 0; i < 3; ++i) {
    q.Infer(xq, &yq);
    model.Infer(xm, &ym);
    EXPECT_LT((yq.cast<double>() - want_q).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT((ym.cast<double>() - want_m).cwiseAbs().maxCoeff(), 1e-4);
  }
}

TEST(MlpTest, BackwardChecksItsInput) {
  Rng rng(13);
  Mlp net({3, 4, 2}, rng);
  EXPECT_THROW(net.Backward(Eigen::MatrixXf::Zero(2, 5)), std::logic_error);
  net.Forward(Eigen::MatrixXf::Zero(3, 5));
  EXPECT_THROW(net.Backward(Eigen::MatrixXf::Zero(2, 4)), std::logic_error);
  EXPECT_THROW(net.Backward(Eigen::MatrixXf::Zero(3, 5)), std::logic_error);
  EXPECT_THROW(net.Forward(Eigen::MatrixXf::Zero(4, 5)), std::invalid_argument);
  EXPECT_NO_THROW(net.Backward(Eigen::MatrixXf::Zero(2, 5)));
}

TEST(MlpTest, RejectsBadSizes) {
  Rng rng(14);
  EXPECT_THROW(Mlp({5}, rng), std::invalid_argument);
  EXPECT_THROW(Mlp({5, 0, 3}, rng), std::invalid_argument);
}

TEST(MlpTest, InitIsDeterministicAndKaimingUniform) {
  Rng a(42), b(42), c(43);
  const Mlp net_a({30, 64, 9}, a), net_b({30, 64, 9}, b), net_c({30, 64, 9}, c);
  EXPECT_EQ(net_a.NumParams(), 30 * 64 + 64 + 64 * 9 + 9);
  EXPECT_EQ(net_a.FlattenParams(), net_b.FlattenParams());
  EXPECT_NE(net_a.FlattenParams(), net_c.FlattenParams());

  const auto& layers = net_a.layers();
  const double bounds[2] = {std::sqrt(6.0 / 30), std::sqrt(3.0 / 64)};  // ReLU gain, then linear
  for (int l = 0; l < 2; ++l) {
    const Eigen::ArrayXf w = layers[l].w.reshaped().array();
    EXPECT_LE(w.abs().maxCoeff(), bounds[l]);
    EXPECT_GT(w.abs().maxCoeff(), 0.9 * bounds[l]);  // uses the whole range
    const double var = (w.cast<double>() - w.cast<double>().mean()).square().mean();
    EXPECT_NEAR(var, bounds[l] * bounds[l] / 3, 0.15 * bounds[l] * bounds[l] / 3) << l;
    EXPECT_EQ(layers[l].b.cwiseAbs().maxCoeff(), 0.0f);
  }
}

TEST(MlpTest, CopyFromAndPolyak) {
  Rng ra(15), rb(16);
  Mlp online({30, 64, 9}, ra), target({30, 64, 9}, rb);
  const std::vector<float> a = online.FlattenParams(), b = target.FlattenParams();
  ASSERT_NE(a, b);

  Mlp soft = target;
  soft.Polyak(online, 0.25f);
  const std::vector<float> s = soft.FlattenParams();
  for (size_t i = 0; i < s.size(); ++i) EXPECT_NEAR(s[i], 0.25f * a[i] + 0.75f * b[i], 1e-6f);
  Mlp full = target;
  full.Polyak(online, 1.0f);
  EXPECT_EQ(full.FlattenParams(), a);

  target.CopyFrom(online);
  EXPECT_EQ(target.FlattenParams(), a);
  // A copy is independent of its source.
  online.layers()[0].w(0, 0) += 1;
  EXPECT_EQ(target.FlattenParams(), a);

  Mlp empty;
  empty.CopyFrom(target);
  EXPECT_EQ(empty.sizes(), target.sizes());
  EXPECT_EQ(empty.FlattenParams(), a);

  Rng rc(17);
  Mlp other({30, 32, 9}, rc);
  EXPECT_THROW(other.CopyFrom(online), std::invalid_argument);
  EXPECT_THROW(other.Polyak(online, 0.5f), std::invalid_argument);
}

TEST(MlpTest, FlattenOrderAndRoundTrip) {
  Rng rng(18);
  Mlp net({3, 4, 2}, rng);
  for (auto& layer : net.layers()) {
    layer.b = RandomMatrix(layer.out(), 1, rng).cast<float>();
    layer.dw = RandomMatrix(layer.out(), layer.in(), rng).cast<float>();
    layer.db = RandomMatrix(layer.out(), 1, rng).cast<float>();
  }
  const auto& l0 = net.layers()[0];
  const auto& l1 = net.layers()[1];
  const std::vector<float> p = net.FlattenParams();
  ASSERT_EQ(p.size(), size_t(3 * 4 + 4 + 4 * 2 + 2));
  EXPECT_EQ(p[0], l0.w(0, 0));
  EXPECT_EQ(p[1], l0.w(1, 0));  // column-major
  EXPECT_EQ(p[4], l0.w(0, 1));
  EXPECT_EQ(p[12], l0.b(0));
  EXPECT_EQ(p[15], l0.b(3));
  EXPECT_EQ(p[16], l1.w(0, 0));
  EXPECT_EQ(p[17], l1.w(1, 0));
  EXPECT_EQ(p[24], l1.b(0));
  const std::vector<float> g = net.FlattenGrads();
  EXPECT_EQ(g[1], l0.dw(1, 0));
  EXPECT_EQ(g[12], l0.db(0));
  EXPECT_EQ(g[25], l1.db(1));

  Rng other_rng(19);
  Mlp copy({3, 4, 2}, other_rng);
  copy.UnflattenParams(p);
  EXPECT_EQ(copy.FlattenParams(), p);
  const Eigen::MatrixXf x = RandomMatrix(3, 5, rng).cast<float>();
  const Eigen::MatrixXf y = net.Forward(x);
  EXPECT_EQ(copy.Forward(x), y);

  EXPECT_THROW(copy.UnflattenParams(std::vector<float>(p.size() - 1)), std::invalid_argument);
  std::vector<float> too_small(3);
  EXPECT_THROW(net.FlattenParams(too_small), std::invalid_argument);
}

TEST(MlpTest, ClipGradNormScalesToTheMaximum) {
  Rng rng(20);
  Mlp net({3, 4, 2}, rng);
  for (auto& layer : net.layers()) {
    layer.dw = RandomMatrix(layer.out(), layer.in(), rng).cast<float>();
    layer.db = RandomMatrix(layer.out(), 1, rng).cast<float>();
  }
  const std::vector<float> before = net.FlattenGrads();
  double sum = 0;
  for (float g : before) sum += double(g) * g;
  const double norm = std::sqrt(sum);
  ASSERT_GT(norm, 1.0);

  EXPECT_NEAR(GradNorm(net), norm, 1e-5);
  EXPECT_NEAR(ClipGradNorm(net, 0.0f), norm, 1e-5);  // disabled
  EXPECT_EQ(net.FlattenGrads(), before);
  EXPECT_NEAR(ClipGradNorm(net, float(2 * norm)), norm, 1e-5);  // below the maximum
  EXPECT_EQ(net.FlattenGrads(), before);

  EXPECT_NEAR(ClipGradNorm(net, 0.5f), norm, 1e-5);
  EXPECT_NEAR(GradNorm(net), 0.5, 1e-5);
  const std::vector<float> after = net.FlattenGrads();
  for (size_t i = 0; i < after.size(); ++i) {
    EXPECT_NEAR(after[i], before[i] * 0.5 / norm, 1e-6);  // same direction
  }
}

// ---- Losses ----

// ---- Fused DQN paths: InferAt and TdHuberForwardBackward against the generic ones ----

// Actions and targets for a TD batch: targets put the residual q(a, j) - target in both Huber
// zones (|r| < delta and beyond), and some actions repeat (rank-one updates add up).
template <typename T>
void TdBatch(const MatrixX<T>& q, Rng& rng, std::vector<int>* actions, std::vector<T>* targets) {
  const int batch = int(q.cols());
  actions->resize(batch);
  targets->resize(batch);
  for (int j = 0; j < batch; ++j) {
    (*actions)[j] = j % 3 == 0 ? 0 : int(rng.Below(uint32_t(q.rows())));
    const double r = (j % 2 == 0 ? 0.6 : 2.5) * (rng.Uniform() < 0.5 ? -1 : 1);
    (*targets)[j] = T(double(q((*actions)[j], j)) - r);
  }
}

// The generic sequence TdHuberForwardBackward replaces; returns the loss, leaves the gradients.
template <typename T>
T GenericTdStep(MlpT<T>& net, const MatrixX<T>& x, const std::vector<int>& actions,
                const std::vector<T>& targets, T delta) {
  net.ZeroGrad();
  const MatrixX<T>& q = net.Forward(x);
  MatrixX<T> g;
  const T loss =
      HuberLoss(q, std::span<const int>(actions), std::span<const T>(targets), delta, &g);
  net.Backward(g);
  return loss;
}

TEST(MlpTest, TdHuberForwardBackwardMatchesTheGenericPath) {
  // No hidden layer, one (the Q-network's shape) and two.
  for (const std::vector<int>& sizes :
       {std::vector<int>{6, 4}, std::vector<int>{6, 9, 5}, std::vector<int>{6, 8, 7, 5}}) {
    Rng rng(31);
    MlpT<double> net(sizes, rng);
    for (auto& layer : net.layers()) layer.b = RandomMatrix(layer.out(), 1, rng, -0.5, 0.5);
    const MatD x = RandomMatrix(6, 11, rng);
    MatD q;
    net.Infer(x, &q);
    std::vector<int> actions;
    std::vector<double> targets;
    TdBatch(q, rng, &actions, &targets);
    const double expected = GenericTdStep(net, x, actions, targets, 1.0);
    const std::vector<double> expected_grads = net.FlattenGrads();
    // Stale gradients are overwritten, not accumulated.
    for (auto& layer : net.layers()) {
      layer.dw.setConstant(7);
      layer.db.setConstant(7);
    }
    const double loss = net.TdHuberForwardBackward(x, actions, targets, 1.0);
    EXPECT_NEAR(loss, expected, 1e-12) << sizes.size();
    const std::vector<double> grads = net.FlattenGrads();
    ASSERT_EQ(grads.size(), expected_grads.size());
    for (size_t i = 0; i < grads.size(); ++i) {
      EXPECT_NEAR(grads[i], expected_grads[i], 1e-12) << sizes.size() << " grad " << i;
    }
    // Backward has no Forward to go back through any more.
    EXPECT_THROW(net.Backward(MatD::Zero(sizes.back(), 11)), std::logic_error);
  }
}

TEST(MlpTest, TdHuberForwardBackwardMatchesFiniteDifferences) {
  Rng rng(32);
  MlpT<double> net({5, 8, 4}, rng);
  for (auto& layer : net.layers()) layer.b = RandomMatrix(layer.out(), 1, rng, -0.5, 0.5);
  const MatD x = RandomMatrix(5, 9, rng);
  ASSERT_GT(MinAbsHiddenPreactivation(net, x), 1e-4) << "pick another seed: input near a kink";
  MatD q;
  net.Infer(x, &q);
  std::vector<int> actions;
  std::vector<double> targets;
  TdBatch(q, rng, &actions, &targets);
  net.TdHuberForwardBackward(x, actions, targets, 1.0);
  const std::vector<double> grads = net.FlattenGrads();
  std::vector<double> params = net.FlattenParams();
  auto loss_at_params = [&] {
    net.UnflattenParams(params);
    MatD qv;
    net.Infer(x, &qv);
    return HuberLoss(qv, std::span<const int>(actions), std::span<const double>(targets), 1.0,
                     nullptr);
  };
  for (size_t i = 0; i < params.size(); ++i) {
    ExpectClose(grads[i], NumericDerivative(loss_at_params, &params[i]),
                "param " + std::to_string(i));
  }
}

TEST(MlpTest, TdHuberForwardBackwardInFloatMatchesTheGenericPath) {
  Rng rng(33);
  Mlp net({30, 64, 17}, rng);
  const Eigen::MatrixXf x = RandomMatrix(30, 64, rng).cast<float>();
  Eigen::MatrixXf q;
  net.Infer(x, &q);
  std::vector<int> actions;
  std::vector<float> targets;
  TdBatch(q, rng, &actions, &targets);
  const float expected = GenericTdStep(net, x, actions, targets, 1.0f);
  const std::vector<float> expected_grads = net.FlattenGrads();
  const float loss = net.TdHuberForwardBackward(x, actions, targets, 1.0f);
  EXPECT_NEAR(loss, expected, 1e-5f * std::abs(expected));
  const std::vector<float> grads = net.FlattenGrads();
  double max_abs = 0;
  for (float g : expected_grads) max_abs = std::max(max_abs, double(std::abs(g)));
  for (size_t i = 0; i < grads.size(); ++i) {
    EXPECT_NEAR(grads[i], expected_grads[i], 1e-5 * max_abs) << i;
  }
  // Deterministic: the same call gives the same bits.
  EXPECT_EQ(net.TdHuberForwardBackward(x, actions, targets, 1.0f), loss);
  EXPECT_EQ(net.FlattenGrads(), grads);
}

TEST(MlpTest, TdHuberForwardBackwardRejectsBadInputUntouched) {
  Rng rng(34);
  Mlp net({4, 6, 3}, rng);
  const Eigen::MatrixXf x = RandomMatrix(4, 2, rng).cast<float>();
  net.ZeroGrad();
  const std::vector<float> targets = {0.0f, 1.0f};
  EXPECT_THROW(net.TdHuberForwardBackward(x, std::vector<int>{0, 3}, targets, 1.0f),
               std::out_of_range);
  EXPECT_THROW(net.TdHuberForwardBackward(x, std::vector<int>{-1, 0}, targets, 1.0f),
               std::out_of_range);
  EXPECT_THROW(net.TdHuberForwardBackward(x, std::vector<int>{0}, targets, 1.0f),
               std::invalid_argument);
  EXPECT_THROW(net.TdHuberForwardBackward(Eigen::MatrixXf::Zero(5, 2), std::vector<int>{0, 1},
                                          targets, 1.0f),
               std::invalid_argument);
  for (float g : net.FlattenGrads()) EXPECT_EQ(g, 0.0f);
}

TEST(MlpTest, InferAtMatchesInfer) {
  for (const std::vector<int>& sizes :
       {std::vector<int>{30, 17}, std::vector<int>{30, 64, 17}, std::vector<int>{30, 16, 8, 5}}) {
    Rng rng(35);
    Mlp net(sizes, rng);
    for (auto& layer : net.layers()) layer.b = RandomMatrix(layer.out(), 1, rng).cast<float>();
    for (int batch : {1, 7, 64}) {
      const Eigen::MatrixXf x = RandomMatrix(30, batch, rng).cast<float>();
      Eigen::MatrixXf q;
      net.Infer(x, &q);
      std::vector<int> rows(batch);
      for (int& r : rows) r = int(rng.Below(uint32_t(sizes.back())));
      std::vector<float> out(batch);
      net.InferAt(x, rows, out);
      for (int j = 0; j < batch; ++j) {
        EXPECT_NEAR(out[j], q(rows[j], j), 1e-5f * (1 + std::abs(q(rows[j], j)))) << j;
      }
    }
  }
  Rng rng(36);
  const Mlp net({3, 4, 2}, rng);
  const Eigen::MatrixXf x = Eigen::MatrixXf::Ones(3, 2);
  std::vector<float> out(2);
  EXPECT_THROW(net.InferAt(x, std::vector<int>{0, 2}, out), std::out_of_range);
  EXPECT_THROW(net.InferAt(x, std::vector<int>{0}, out), std::invalid_argument);
  EXPECT_THROW(net.InferAt(Eigen::MatrixXf::Ones(2, 2), std::vector<int>{0, 1}, out),
               std::invalid_argument);
}

TEST(HuberLossTest, ElementwiseValueAndGradientInBothZones) {
  const double delta = 1.0;
  MatD pred(2, 4);
  MatD target = MatD::Zero(2, 4);
  // residuals: quadratic zone |r| < 1 and linear zone |r| > 1, both signs, off the kink at 1
  pred << 0.5, -0.3, 2.5, -3.0, 0.1, 1.7, -1.4, 0.8;
  target(1, 1) = 0.2;  // r = 1.5
  double expected = 0;
  int linear_zone = 0;
  for (Eigen::Index i = 0; i < pred.size(); ++i) {
    const double r = std::abs(pred.data()[i] - target.data()[i]);
    expected += r <= delta ? 0.5 * r * r : delta * (r - 0.5 * delta);
    linear_zone += r > delta;
  }
  expected /= 8;
  ASSERT_EQ(linear_zone, 4);
  MatD grad;
  EXPECT_NEAR(HuberLoss(pred, target, delta, &grad), expected, 1e-12);
  CheckGradient([&] { return HuberLoss(pred, target, delta, nullptr); }, &pred, grad, "huber");
  EXPECT_NEAR(grad(0, 3), -1.0 / 8, 1e-12);  // linear zone: slope delta / n
  EXPECT_NEAR(grad(0, 0), 0.5 / 8, 1e-12);   // quadratic zone: r / n
  // A smaller delta moves elements into the linear zone; still consistent.
  MatD grad_small;
  HuberLoss(pred, target, 0.25, &grad_small);
  CheckGradient([&] { return HuberLoss(pred, target, 0.25, nullptr); }, &pred, grad_small,
                "huber delta 0.25");
}

TEST(HuberLossTest, DqnVariantOnlyTouchesChosenActions) {
  Rng rng(21);
  MatD q = RandomMatrix(4, 5, rng, -2, 2);
  const std::vector<int> actions = {0, 3, 1, 1, 2};
  std::vector<double> targets(5);
  // residuals 0.4, -0.7 (quadratic) and 2.2, -1.6, 3.1 (linear) at delta = 1
  const double residuals[5] = {0.4, -0.7, 2.2, -1.6, 3.1};
  for (int j = 0; j < 5; ++j) targets[j] = q(actions[j], j) - residuals[j];
  double expected = 0;
  for (double r : residuals) {
    expected += std::abs(r) <= 1 ? 0.5 * r * r : std::abs(r) - 0.5;
  }
  expected /= 5;
  MatD grad;
  EXPECT_NEAR(HuberLoss(q, actions, targets, 1.0, &grad), expected, 1e-12);
  ASSERT_EQ(grad.rows(), 4);
  ASSERT_EQ(grad.cols(), 5);
  for (int j = 0; j < 5; ++j) {
    for (int a = 0; a < 4; ++a) {
      if (a != actions[j]) {
        EXPECT_EQ(grad(a, j), 0.0);
      }
    }
  }
  EXPECT_NEAR(grad(2, 4), 1.0 / 5, 1e-12);
  EXPECT_NEAR(grad(3, 1), -0.7 / 5, 1e-12);
  CheckGradient([&] { return HuberLoss(q, actions, targets, 1.0, nullptr); }, &q, grad,
                "dqn huber");
}

TEST(HuberLossTest, DqnVariantRejectsBadInput) {
  const Eigen::MatrixXf q = Eigen::MatrixXf::Zero(3, 2);
  Eigen::MatrixXf grad;
  const std::vector<float> targets = {0.0f, 1.0f};
  EXPECT_THROW(HuberLoss(q, std::vector<int>{0, 3}, targets, 1.0f, &grad), std::out_of_range);
  EXPECT_THROW(HuberLoss(q, std::vector<int>{0, -1}, targets, 1.0f, &grad), std::out_of_range);
  EXPECT_THROW(HuberLoss(q, std::vector<int>{0}, targets, 1.0f, &grad), std::invalid_argument);
  EXPECT_NEAR(HuberLoss(q, std::vector<int>{0, 2}, targets, 1.0f, &grad), 0.25f, 1e-7f);
}

TEST(MseLossTest, ValueAndGradient) {
  Rng rng(22);
  MatD pred = RandomMatrix(3, 4, rng);
  const MatD target = RandomMatrix(3, 4, rng);
  MatD grad;
  const double loss = MseLoss(pred, target, &grad);
  EXPECT_NEAR(loss, (pred - target).squaredNorm() / 12, 1e-12);
  EXPECT_TRUE(grad.isApprox(2 * (pred - target) / 12));
  CheckGradient([&] { return MseLoss(pred, target, nullptr); }, &pred, grad, "mse");
  EXPECT_THROW(MseLoss(pred, MatD(3, 3), &grad), std::invalid_argument);
}

TEST(GaussianNllLossTest, ValueAtTheStandardNormal) {
  const MatD zero = MatD::Zero(1, 1);
  EXPECT_NEAR(GaussianNllLoss(zero, zero, zero, -5, 2, nullptr, nullptr),
              0.5 * std::log(2 * std::numbers::pi), 1e-12);
  MatD t(1, 1);
  t << 2.0;  // z = 2 / e
  MatD ls(1, 1);
  ls << 1.0;
  EXPECT_NEAR(GaussianNllLoss(zero, ls, t, -5, 2, nullptr, nullptr),
              0.5 * std::pow(2 / std::exp(1.0), 2) + 1 + 0.5 * std::log(2 * std::numbers::pi),
              1e-12);
}

TEST(GaussianNllLossTest, GradientsMatchFiniteDifferences) {
  Rng rng(23);
  MatD mean = RandomMatrix(4, 5, rng);
  MatD log_std = RandomMatrix(4, 5, rng, -1.5, 0.8);  // inside [-2, 1]
  const MatD target = RandomMatrix(4, 5, rng, -2, 2);
  MatD dmean, dlog_std;
  GaussianNllLoss(mean, log_std, target, -2.0, 1.0, &dmean, &dlog_std);
  auto loss = [&] { return GaussianNllLoss(mean, log_std, target, -2.0, 1.0, nullptr, nullptr); };
  CheckGradient(loss, &mean, dmean, "dmean");
  CheckGradient(loss, &log_std, dlog_std, "dlog_std");
}

TEST(GaussianNllLossTest, ClampedLogStdHasZeroGradient) {
  Rng rng(24);
  MatD mean = RandomMatrix(2, 3, rng);
  MatD log_std(2, 3);
  log_std << -4.0, 0.3, 2.5, -0.6, -3.0, 1.8;  // range [-2, 1]: four elements are outside
  const MatD target = RandomMatrix(2, 3, rng);
  MatD dmean, dlog_std;
  const double loss = GaussianNllLoss(mean, log_std, target, -2.0, 1.0, &dmean, &dlog_std);
  EXPECT_EQ(dlog_std(0, 0), 0.0);
  EXPECT_EQ(dlog_std(0, 2), 0.0);
  EXPECT_EQ(dlog_std(1, 1), 0.0);
  EXPECT_EQ(dlog_std(1, 2), 0.0);
  EXPECT_NE(dlog_std(0, 1), 0.0);
  // The loss is the one at the clamped values, and the mean gradient uses the clamped s.
  const MatD clamped = log_std.cwiseMax(-2.0).cwiseMin(1.0);
  MatD dmean_clamped;
  EXPECT_NEAR(GaussianNllLoss(mean, clamped, target, -2.0, 1.0, &dmean_clamped, nullptr), loss,
              1e-12);
  EXPECT_TRUE(dmean.isApprox(dmean_clamped));
  auto f = [&] { return GaussianNllLoss(mean, log_std, target, -2.0, 1.0, nullptr, nullptr); };
  CheckGradient(f, &log_std, dlog_std, "clamped dlog_std");
  CheckGradient(f, &mean, dmean, "clamped dmean");
}

}  // namespace
}  // namespace ddq::nn
