// Float32 MLPs in Eigen: Linear and ReLU layers as forward/backward pairs, an Mlp that caches
// what its backward pass needs, and the losses the learners use (Huber TD, MSE, Gaussian NLL).
//
// Layout: one column per sample. Activations are (features, B) matrices, a Linear layer holds
// W (out, in) and b (out), and y = W x + b. Column-major Eigen then stores each sample's features
// contiguously, and every product is one GEMM over the whole batch.
//
// Everything is a template on the scalar so the finite-difference tests can run in double;
// float (`Linear`, `Mlp`) is what the learners use. Both are instantiated in nn.cc.
//
// Gradients accumulate (+=) into dw/db until ZeroGrad(), as in PyTorch (the fused DQN step,
// TdHuberForwardBackward, overwrites them instead). Losses return the mean over the batch and
// write a gradient already divided by the element (or sample) count.
//
// Aliasing: an output argument must not be one of the same call's inputs unless the comment
// says otherwise. Threading: a const Mlp may be used from many threads at once (Infer); the
// non-const methods (Forward/Backward/...) need exclusive access.
#pragma once

#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

// GCC 12's AVX-512 intrinsics (_mm512_undefined_*) trip -W(maybe-)uninitialized inside Eigen's
// packing code, in Release for double and under the sanitizers for float (GCC bug 105593, fixed
// in GCC 13). The warnings concern the compiler's own headers, so they are silenced for Eigen.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <Eigen/Core>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#include "core/base/rng.h"
#include "core/nn/nn_fwd.h"

namespace ddq::nn {

template <typename T>
using MatrixX = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
template <typename T>
using VectorX = Eigen::Matrix<T, Eigen::Dynamic, 1>;
// The matrices a loss writes, non-deduced (T comes from the inputs) so that a caller may pass
// nullptr for a gradient it does not need.
template <typename T>
using OutMatrix = std::type_identity_t<MatrixX<T>>;

// A fully connected layer, y = W x + b.
template <typename T>
struct LinearT {
  MatrixX<T> w, dw;  // (out, in); dw accumulates dL/dW
  VectorX<T> b, db;  // (out);     db accumulates dL/db

  LinearT() = default;
  // Zero weights, biases and gradients (Mlp does the random initialisation).
  LinearT(int in, int out);

  int in() const { return int(w.cols()); }
  int out() const { return int(w.rows()); }
  int NumParams() const { return int(w.size() + b.size()); }

  // x: (in, B) -> y: (out, B). y is resized (a no-op when the shape already matches).
  void Forward(const MatrixX<T>& x, MatrixX<T>* y) const;
  // x: (in, B), the Forward input; dy: (out, B) = dL/dy.
  // dw += dy x^T (out, in); db += sum over the batch of dy (out); dx = W^T dy (in, B), written
  // (not accumulated) when dx != nullptr. dx must not alias x or dy.
  void Backward(const MatrixX<T>& x, const MatrixX<T>& dy, MatrixX<T>* dx);
  void ZeroGrad();
};

// ReLU. x, y, dy, dx: (n, B), any shape as long as they agree.
// y = max(x, 0); y may alias x.
template <typename T>
void Relu(const MatrixX<T>& x, MatrixX<T>* y);
template <typename T>
void ReluInPlace(MatrixX<T>* x);
// dx = dy where y > 0, else 0. `y` may be the ReLU's output or its input (same sign pattern);
// at exactly 0 the gradient is taken as 0. dx may alias dy.
template <typename T>
void ReluBackward(const MatrixX<T>& y, const MatrixX<T>& dy, MatrixX<T>* dx);
template <typename T>
void ReluBackwardInPlace(const MatrixX<T>& y, MatrixX<T>* dy);

// A multilayer perceptron: Linear layers with ReLU between them and a linear output.
template <typename T>
class MlpT {
 public:
  MlpT() = default;
  // sizes = {in, hidden..., out}, at least two entries, all > 0 (e.g. {30, 64, 9}).
  // Weights are Kaiming-uniform from `rng`, drawn layer by layer in the flatten order:
  // U(-sqrt(6 / fan_in), +sqrt(6 / fan_in)) for layers followed by a ReLU (gain sqrt 2), and
  // U(-sqrt(3 / fan_in), +sqrt(3 / fan_in)) for the linear output layer (gain 1), so outputs
  // start at about unit variance rather than twice it. Biases start at zero.
  // Throws std::invalid_argument on bad sizes.
  MlpT(const std::vector<int>& sizes, Rng& rng);

  const std::vector<int>& sizes() const { return sizes_; }
  int in_dim() const { return sizes_.empty() ? 0 : sizes_.front(); }
  int out_dim() const { return sizes_.empty() ? 0 : sizes_.back(); }
  int NumParams() const;
  std::vector<LinearT<T>>& layers() { return layers_; }
  const std::vector<LinearT<T>>& layers() const { return layers_; }

  // x: (in, B) -> (out, B). Keeps a copy of x and every layer's output for Backward. The result
  // is an internal buffer, valid until the next Forward. No heap allocation when B is the same
  // as in the previous call.
  const MatrixX<T>& Forward(const MatrixX<T>& x);
  // dy: (out, B) = dL/d(output of the last Forward), same B. Accumulates every layer's dw/db.
  // dx: (in, B) = dL/dx, written when non-null. dy may be the matrix Forward returned.
  // Throws std::logic_error if there was no Forward or the shape of dy does not match it.
  void Backward(const MatrixX<T>& dy, MatrixX<T>* dx = nullptr);
  void ZeroGrad();

  // Inference only: x: (in, B) -> y: (out, B). Touches no member, so it may run on a const Mlp
  // from several threads at once (while nothing modifies it). Hidden activations live in
  // thread_local buffers that only grow: no heap allocation once a thread has seen its largest
  // hidden layer x batch, and none for y when its shape already matches. y may alias x.
  void Infer(const MatrixX<T>& x, MatrixX<T>* y) const;
  // Inference of one output per sample: out[j] = Infer(x)(rows[j], j) for x: (in, B), rows and
  // out of B entries, rows[j] in [0, out_dim()). The output layer computes only those B values
  // (a dot product each) instead of the whole (out, B) product. Same threading and allocation
  // rules as Infer. Throws std::invalid_argument on a size mismatch, std::out_of_range on a row
  // outside [0, out_dim()).
  void InferAt(const MatrixX<T>& x, std::span<const int> rows, std::span<T> out) const;

  // The DQN update's forward and backward pass in one: the same result (to rounding) as
  //   ZeroGrad(); q = Forward(x); l = HuberLoss(q, actions, targets, delta, &g); Backward(g);
  // i.e. every layer's dw/db is overwritten (not accumulated) with the gradient of the mean
  // Huber TD loss, which is returned. It uses that dL/dq is non-zero only at the taken actions:
  // the output layer computes q(actions[j], j) alone (a dot product per sample), and its
  // backward pass is a rank-one update per sample instead of two (out, B) products.
  // x: (in, B); actions, targets: B entries. x is read, not copied, and must not be modified
  // during the call. Afterwards Backward() needs a new Forward() first (std::logic_error).
  // Throws std::invalid_argument on a size mismatch and std::out_of_range on an action outside
  // [0, out_dim()), both before anything is modified.
  T TdHuberForwardBackward(const MatrixX<T>& x, std::span<const int> actions,
                           std::type_identity_t<std::span<const T>> targets,
                           std::type_identity_t<T> delta);

  // True if `other` has the same layer sizes.
  bool SameShape(const MlpT& other) const { return sizes_ == other.sizes_; }
  // Parameters (not gradients) from `src`, e.g. online -> target network. An Mlp with no layers
  // takes src's shape; otherwise the shapes must agree (std::invalid_argument).
  void CopyFrom(const MlpT& src);
  // Soft target update: p = tau * src.p + (1 - tau) * p, tau in [0, 1]. Same shape required.
  void Polyak(const MlpT& src, T tau);

  // Flat parameter order: layer0 w (column-major, Eigen's storage order), layer0 b, layer1 w,
  // layer1 b, ... NumParams() values. Stable: checkpoints and weight messages rely on it.
  std::vector<T> FlattenParams() const;
  void FlattenParams(std::span<T> out) const;  // out.size() == NumParams()
  // Throws std::invalid_argument unless flat.size() == NumParams().
  void UnflattenParams(std::span<const T> flat);
  // Gradients in the same order.
  std::vector<T> FlattenGrads() const;
  void FlattenGrads(std::span<T> out) const;
  // Overwrites every gradient from `flat` (the FlattenGrads order), e.g. after a learner group has
  // averaged them. Throws std::invalid_argument unless flat.size() == NumParams().
  void UnflattenGrads(std::span<const T> flat);

 private:
  std::vector<int> sizes_;
  std::vector<LinearT<T>> layers_;
  // acts_[0] = the last Forward input, acts_[l + 1] = output of layer l (after its ReLU for
  // hidden layers). (sizes_[l], B).
  std::vector<MatrixX<T>> acts_;
  // grads_[l] = dL/d acts_[l] during Backward, for the hidden activations l = 1 .. L-1.
  std::vector<MatrixX<T>> grads_;
  // dw_scratch_[l]: (in, out), dw^T of layer l when it is computed transposed (see nn.cc).
  std::vector<MatrixX<T>> dw_scratch_;
  // TdHuberForwardBackward: the output layer's W^T (in, out) and dW^T (in, out), so that the
  // per-sample rows of W and dW are contiguous columns.
  MatrixX<T> out_wt_, out_dwt_;
  int batch_ = -1;  // B of the last Forward; -1 before the first
};

using Linear = LinearT<float>;
using Mlp = MlpT<float>;

// Huber loss, elementwise over pred and target (n, B):
// r = pred - target; 0.5 r^2 if |r| <= delta, else delta (|r| - 0.5 delta). Returns the mean
// over all n * B elements; grad (n, B) = clamp(r, -delta, delta) / (n B) when non-null.
// grad may alias pred or target.
template <typename T>
T HuberLoss(const MatrixX<T>& pred, const MatrixX<T>& target, std::type_identity_t<T> delta,
            OutMatrix<T>* grad);

// Huber TD loss for DQN. q: (A, B) the online Q-values, actions[j] in [0, A) the action taken in
// sample j, targets[j] its TD target; actions and targets have B entries. Returns the mean over
// the B samples of Huber(q(actions[j], j) - targets[j]); grad (A, B) is zero except at the chosen
// actions, where it is clamp(r, -delta, delta) / B. Throws std::invalid_argument on a size
// mismatch and std::out_of_range on an action outside [0, A). grad may not alias q.
template <typename T>
T HuberLoss(const MatrixX<T>& q, std::span<const int> actions,
            std::type_identity_t<std::span<const T>> targets, std::type_identity_t<T> delta,
            OutMatrix<T>* grad);

// Mean squared error over all elements: mean((pred - target)^2), grad = 2 (pred - target) / (n B).
// No 1/2 factor. grad may alias pred or target.
template <typename T>
T MseLoss(const MatrixX<T>& pred, const MatrixX<T>& target, OutMatrix<T>* grad);

// Gaussian negative log-likelihood of target under N(mean, s^2), s = exp(clamp(log_std,
// min_log_std, max_log_std)), all (n, B). Per element 0.5 ((t - m) / s)^2 + log s + 0.5 log 2 pi;
// returns the mean over all elements. dmean = (m - t) / s^2 / (n B); dlog_std =
// (1 - ((t - m) / s)^2) / (n B) where min_log_std <= log_std <= max_log_std and 0 outside (the
// clamp's gradient). Either gradient pointer may be null; they must not alias the inputs.
template <typename T>
T GaussianNllLoss(const MatrixX<T>& mean, const MatrixX<T>& log_std, const MatrixX<T>& target,
                  std::type_identity_t<T> min_log_std, std::type_identity_t<T> max_log_std,
                  OutMatrix<T>* dmean, OutMatrix<T>* dlog_std);

// Global L2 norm over every layer's dw and db.
template <typename T>
T GradNorm(const MlpT<T>& net);
// Scales all gradients by max_norm / norm when norm > max_norm; max_norm <= 0 disables the
// clipping. Returns the norm before clipping.
template <typename T>
T ClipGradNorm(MlpT<T>& net, std::type_identity_t<T> max_norm);

}  // namespace ddq::nn
