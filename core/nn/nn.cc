#include "core/nn/nn.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace ddq::nn {
namespace {

std::string ShapeString(Eigen::Index rows, Eigen::Index cols) {
  return "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")";
}

template <typename T>
void CheckSameShape(const char* what, const MatrixX<T>& a, const MatrixX<T>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    throw std::invalid_argument(std::string(what) + ": shapes differ, " +
                                ShapeString(a.rows(), a.cols()) + " vs " +
                                ShapeString(b.rows(), b.cols()));
  }
  if (a.size() == 0) throw std::invalid_argument(std::string(what) + ": empty input");
}

// db += sum over columns of dy, one contiguous column at a time (rowwise().sum() on a
// column-major matrix walks rows with a stride).
template <typename T>
void AccumulateColumnSum(const MatrixX<T>& dy, VectorX<T>* db) {
  const Eigen::Index n = dy.rows();
  T* out = db->data();
  for (Eigen::Index j = 0; j < dy.cols(); ++j) {
    const T* col = dy.data() + j * n;
    for (Eigen::Index i = 0; i < n; ++i) out[i] += col[i];
  }
}

// x: (in, B) -> y = W x + b: (out, B), then ReLU in place if `relu`. y is already (out, B);
// x and y are MatrixX or Map (both contiguous). The bias is written first and the product
// accumulated onto it: Eigen's `y = W x` zeroes y before its GEMM anyway (GEMM always
// accumulates), so the bias add costs nothing extra.
template <typename T, typename In, typename Out>
void AffineInto(const LinearT<T>& layer, const In& x, bool relu, Out& y) {
  y.colwise() = layer.b;
  y.noalias() += layer.w * x;  // (out, in) (in, B)
  if (relu) {
    T* v = y.data();
    for (Eigen::Index i = 0; i < y.size(); ++i) v[i] = std::max(v[i], T(0));
  }
}

template <typename T>
void AffineForward(const LinearT<T>& layer, const MatrixX<T>& x, bool relu, MatrixX<T>* y) {
  y->resize(layer.w.rows(), x.cols());  // a no-op when the shape already matches
  AffineInto(layer, x, relu, *y);
}

// dw += dy x^T for dy: (out, B), x: (in, B). Eigen's GEMM kernel is poor when the destination
// has few rows (9 actions: its row blocking is 48 at AVX-512), so when out < in it computes the
// transpose, x dy^T (in, out), into `scratch` and adds that; for the 9 x 64 output layer this
// halves the time. The results agree to rounding.
template <typename T>
void AccumulateWeightGrad(const MatrixX<T>& dy, const MatrixX<T>& x, MatrixX<T>* scratch,
                          MatrixX<T>* dw) {
  if (dw->rows() < dw->cols()) {
    scratch->resize(dw->cols(), dw->rows());
    scratch->noalias() = x * dy.transpose();  // (in, B) (B, out)
    *dw += scratch->transpose();
  } else {
    dw->noalias() += dy * x.transpose();  // (out, B) (B, in)
  }
}

// dw = dy x^T, overwritten: AccumulateWeightGrad's product without the accumulation.
template <typename T>
void SetWeightGrad(const MatrixX<T>& dy, const MatrixX<T>& x, MatrixX<T>* scratch, MatrixX<T>* dw) {
  if (dw->rows() < dw->cols()) {
    scratch->resize(dw->cols(), dw->rows());
    scratch->noalias() = x * dy.transpose();  // (in, B) (B, out)
    *dw = scratch->transpose();
  } else {
    dw->noalias() = dy * x.transpose();  // (out, B) (B, in)
  }
}

// Throws unless `rows` and `other` have `batch` entries and every row is in [0, num_rows).
void CheckRows(const char* what, const char* noun, std::span<const int> rows, size_t other,
               Eigen::Index batch, int num_rows) {
  if (batch == 0) throw std::invalid_argument(std::string(what) + ": empty batch");
  if (rows.size() != size_t(batch) || other != size_t(batch)) {
    throw std::invalid_argument(std::string(what) + ": x has " + std::to_string(batch) +
                                " samples, " + std::to_string(rows.size()) + " " + noun + "s and " +
                                std::to_string(other) + " values");
  }
  for (size_t j = 0; j < rows.size(); ++j) {
    if (rows[j] < 0 || rows[j] >= num_rows) {
      throw std::out_of_range(std::string(what) + ": " + noun + " " + std::to_string(rows[j]) +
                              " of sample " + std::to_string(j) + " is outside [0, " +
                              std::to_string(num_rows) + ")");
    }
  }
}

}  // namespace

// ---- Linear ----

template <typename T>
LinearT<T>::LinearT(int in, int out)
    : w(MatrixX<T>::Zero(out, in)),
      dw(MatrixX<T>::Zero(out, in)),
      b(VectorX<T>::Zero(out)),
      db(VectorX<T>::Zero(out)) {}

template <typename T>
void LinearT<T>::Forward(const MatrixX<T>& x, MatrixX<T>* y) const {
  if (x.rows() != w.cols()) {
    throw std::invalid_argument("Linear::Forward: x is " + ShapeString(x.rows(), x.cols()) +
                                ", expected " + std::to_string(w.cols()) + " rows");
  }
  if (y == &x) throw std::invalid_argument("Linear::Forward: y aliases x");
  AffineForward(*this, x, /*relu=*/false, y);
}

template <typename T>
void LinearT<T>::Backward(const MatrixX<T>& x, const MatrixX<T>& dy, MatrixX<T>* dx) {
  if (x.rows() != w.cols() || dy.rows() != w.rows() || x.cols() != dy.cols()) {
    throw std::invalid_argument("Linear::Backward: x " + ShapeString(x.rows(), x.cols()) +
                                " and dy " + ShapeString(dy.rows(), dy.cols()) + " do not fit W " +
                                ShapeString(w.rows(), w.cols()));
  }
  if (dx == &x || dx == &dy) throw std::invalid_argument("Linear::Backward: dx aliases x or dy");
  dw.noalias() += dy * x.transpose();  // (out, B) (B, in)
  AccumulateColumnSum(dy, &db);
  if (dx != nullptr) {
    dx->resize(w.cols(), dy.cols());
    dx->noalias() = w.transpose() * dy;  // (in, out) (out, B)
  }
}

template <typename T>
void LinearT<T>::ZeroGrad() {
  dw.setZero();
  db.setZero();
}

// ---- ReLU ----

template <typename T>
void Relu(const MatrixX<T>& x, MatrixX<T>* y) {
  y->resize(x.rows(), x.cols());  // no-op when y aliases x
  const T* in = x.data();
  T* out = y->data();
  for (Eigen::Index i = 0; i < x.size(); ++i) out[i] = std::max(in[i], T(0));
}

template <typename T>
void ReluInPlace(MatrixX<T>* x) {
  Relu(*x, x);
}

template <typename T>
void ReluBackward(const MatrixX<T>& y, const MatrixX<T>& dy, MatrixX<T>* dx) {
  if (y.rows() != dy.rows() || y.cols() != dy.cols()) {
    throw std::invalid_argument("ReluBackward: y " + ShapeString(y.rows(), y.cols()) + " vs dy " +
                                ShapeString(dy.rows(), dy.cols()));
  }
  dx->resize(dy.rows(), dy.cols());  // no-op when dx aliases dy
  const T* mask = y.data();
  const T* g = dy.data();
  T* out = dx->data();
  for (Eigen::Index i = 0; i < dy.size(); ++i) out[i] = mask[i] > T(0) ? g[i] : T(0);
}

template <typename T>
void ReluBackwardInPlace(const MatrixX<T>& y, MatrixX<T>* dy) {
  ReluBackward(y, *dy, dy);
}

// ---- Mlp ----

template <typename T>
MlpT<T>::MlpT(const std::vector<int>& sizes, Rng& rng) : sizes_(sizes) {
  if (sizes.size() < 2) throw std::invalid_argument("Mlp: need at least {in, out} sizes");
  for (int s : sizes) {
    if (s <= 0) throw std::invalid_argument("Mlp: layer sizes must be > 0");
  }
  const int num_layers = int(sizes.size()) - 1;
  layers_.reserve(num_layers);
  for (int l = 0; l < num_layers; ++l) {
    LinearT<T>& layer = layers_.emplace_back(sizes[l], sizes[l + 1]);
    const bool followed_by_relu = l + 1 < num_layers;
    const double bound = std::sqrt((followed_by_relu ? 6.0 : 3.0) / sizes[l]);
    T* w = layer.w.data();
    for (Eigen::Index i = 0; i < layer.w.size(); ++i) w[i] = T(rng.Uniform(-bound, bound));
  }
  acts_.resize(sizes.size());
  grads_.resize(sizes.size());
  dw_scratch_.resize(num_layers);
}

template <typename T>
int MlpT<T>::NumParams() const {
  int n = 0;
  for (const auto& layer : layers_) n += layer.NumParams();
  return n;
}

template <typename T>
const MatrixX<T>& MlpT<T>::Forward(const MatrixX<T>& x) {
  if (layers_.empty()) throw std::logic_error("Mlp::Forward on an empty network");
  if (x.rows() != in_dim()) {
    throw std::invalid_argument("Mlp::Forward: x is " + ShapeString(x.rows(), x.cols()) +
                                ", expected " + std::to_string(in_dim()) + " rows");
  }
  acts_[0] = x;  // reuses the buffer when the shape matches
  const int num_layers = int(layers_.size());
  for (int l = 0; l < num_layers; ++l) {
    AffineForward(layers_[l], acts_[l], /*relu=*/l + 1 < num_layers, &acts_[l + 1]);
  }
  batch_ = int(x.cols());
  return acts_.back();
}

template <typename T>
void MlpT<T>::Backward(const MatrixX<T>& dy, MatrixX<T>* dx) {
  if (batch_ < 0) throw std::logic_error("Mlp::Backward before Forward");
  if (dy.rows() != out_dim() || dy.cols() != batch_) {
    throw std::logic_error("Mlp::Backward: dy is " + ShapeString(dy.rows(), dy.cols()) +
                           ", the last Forward gave " + ShapeString(out_dim(), batch_));
  }
  if (dx == &dy) throw std::invalid_argument("Mlp::Backward: dx aliases dy");
  const MatrixX<T>* g = &dy;  // dL/d(output of layer l)
  for (int l = int(layers_.size()) - 1; l >= 0; --l) {
    LinearT<T>& layer = layers_[l];
    const MatrixX<T>& x = acts_[l];
    AccumulateWeightGrad(*g, x, &dw_scratch_[l], &layer.dw);
    AccumulateColumnSum(*g, &layer.db);
    if (l > 0) {
      // x is the ReLU output of layer l - 1: its sign pattern is the ReLU's mask.
      MatrixX<T>& gx = grads_[l];
      gx.resize(x.rows(), x.cols());
      gx.noalias() = layer.w.transpose() * *g;  // (in, out) (out, B)
      ReluBackwardInPlace(x, &gx);
      g = &gx;
    } else if (dx != nullptr) {
      dx->resize(x.rows(), x.cols());
      dx->noalias() = layer.w.transpose() * *g;
    }
  }
}

template <typename T>
void MlpT<T>::ZeroGrad() {
  for (auto& layer : layers_) layer.ZeroGrad();
}

template <typename T>
void MlpT<T>::Infer(const MatrixX<T>& x, MatrixX<T>* y) const {
  if (layers_.empty()) throw std::logic_error("Mlp::Infer on an empty network");
  if (x.rows() != in_dim()) {
    throw std::invalid_argument("Mlp::Infer: x is " + ShapeString(x.rows(), x.cols()) +
                                ", expected " + std::to_string(in_dim()) + " rows");
  }
  // Hidden activations go to two ping-pong buffers per thread (and scalar type) that only ever
  // grow, so once a thread has seen its largest layer x batch, Infer allocates nothing, even
  // when calls alternate between networks or batch sizes.
  thread_local std::vector<T> scratch[2];
  const int num_layers = int(layers_.size());
  const Eigen::Index batch = x.cols();
  const T* in = x.data();  // (layers_[l].in(), batch), contiguous
  for (int l = 0; l < num_layers; ++l) {
    const LinearT<T>& layer = layers_[l];
    const Eigen::Map<const MatrixX<T>> in_map(in, layer.in(), batch);
    const bool last = l + 1 == num_layers;
    // A one-layer net writing over its own input goes through scratch; past layer 0 the input
    // already is scratch, so the output layer may write to *y even if y is &x.
    if (last && (y != &x || l > 0)) {
      y->resize(layer.out(), batch);
      Eigen::Map<MatrixX<T>> out(y->data(), layer.out(), batch);
      AffineInto(layer, in_map, /*relu=*/false, out);
      return;
    }
    std::vector<T>& buf = scratch[l % 2];
    if (buf.size() < size_t(layer.out() * batch)) buf.resize(size_t(layer.out() * batch));
    Eigen::Map<MatrixX<T>> out(buf.data(), layer.out(), batch);
    AffineInto(layer, in_map, /*relu=*/!last, out);
    in = buf.data();
  }
  // Only the aliased one-layer case gets here, with the result in scratch[0].
  *y = Eigen::Map<const MatrixX<T>>(in, out_dim(), batch);
}

template <typename T>
void MlpT<T>::InferAt(const MatrixX<T>& x, std::span<const int> rows, std::span<T> out) const {
  if (layers_.empty()) throw std::logic_error("Mlp::InferAt on an empty network");
  if (x.rows() != in_dim()) {
    throw std::invalid_argument("Mlp::InferAt: x is " + ShapeString(x.rows(), x.cols()) +
                                ", expected " + std::to_string(in_dim()) + " rows");
  }
  CheckRows("Mlp::InferAt", "row", rows, out.size(), x.cols(), out_dim());
  // Hidden layers as in Infer (own buffers: InferAt and Infer may interleave on a thread).
  thread_local std::vector<T> scratch[2], wt_buf;
  const int num_layers = int(layers_.size());
  const Eigen::Index batch = x.cols();
  const T* in = x.data();
  for (int l = 0; l + 1 < num_layers; ++l) {
    const LinearT<T>& layer = layers_[l];
    const Eigen::Map<const MatrixX<T>> in_map(in, layer.in(), batch);
    std::vector<T>& buf = scratch[l % 2];
    if (buf.size() < size_t(layer.out() * batch)) buf.resize(size_t(layer.out() * batch));
    Eigen::Map<MatrixX<T>> h(buf.data(), layer.out(), batch);
    AffineInto(layer, in_map, /*relu=*/true, h);
    in = buf.data();
  }
  const LinearT<T>& last = layers_.back();
  const Eigen::Map<const MatrixX<T>> h(in, last.in(), batch);
  if (wt_buf.size() < size_t(last.w.size())) wt_buf.resize(size_t(last.w.size()));
  Eigen::Map<MatrixX<T>> wt(wt_buf.data(), last.in(), last.out());
  wt = last.w.transpose();  // row r of W as a contiguous column
  for (Eigen::Index j = 0; j < batch; ++j) {
    const int r = rows[j];
    out[j] = wt.col(r).dot(h.col(j)) + last.b[r];
  }
}

template <typename T>
T MlpT<T>::TdHuberForwardBackward(const MatrixX<T>& x, std::span<const int> actions,
                                  std::type_identity_t<std::span<const T>> targets,
                                  std::type_identity_t<T> delta) {
  if (layers_.empty()) throw std::logic_error("Mlp::TdHuberForwardBackward on an empty network");
  if (x.rows() != in_dim()) {
    throw std::invalid_argument("Mlp::TdHuberForwardBackward: x is " +
                                ShapeString(x.rows(), x.cols()) + ", expected " +
                                std::to_string(in_dim()) + " rows");
  }
  CheckRows("Mlp::TdHuberForwardBackward", "action", actions, targets.size(), x.cols(), out_dim());
  batch_ = -1;  // acts_ no longer describe a Forward that Backward could use
  const int num_layers = int(layers_.size());
  const Eigen::Index batch = x.cols();
  // Forward through the hidden layers; acts_[0] (a copy of x) is not needed: x itself is used.
  for (int l = 0; l + 1 < num_layers; ++l) {
    AffineForward(layers_[l], l == 0 ? x : acts_[l], /*relu=*/true, &acts_[l + 1]);
  }
  const MatrixX<T>& h = num_layers > 1 ? acts_[num_layers - 1] : x;  // output layer's input
  LinearT<T>& out = layers_.back();
  out_wt_ = out.w.transpose();
  out_dwt_.setZero(out.in(), out.out());
  out.db.setZero();
  MatrixX<T>* gh = nullptr;  // dL/dh when h is a hidden activation
  if (num_layers > 1) {
    gh = &grads_[num_layers - 1];
    gh->resize(h.rows(), batch);
  }
  // Output layer: q = W(a, :) h + b(a) per sample, the Huber loss on q - target, and the
  // gradient, clamp(r, -delta, delta) / B at the taken action only.
  const T inv_b = T(1) / T(batch);
  double sum = 0;
  for (Eigen::Index j = 0; j < batch; ++j) {
    const int a = actions[j];
    const T q = out_wt_.col(a).dot(h.col(j)) + out.b[a];
    const T r = q - targets[j];
    const T abs_r = std::abs(r);
    sum += abs_r <= delta ? T(0.5) * r * r : delta * (abs_r - T(0.5) * delta);
    const T g = std::clamp(r, -delta, delta) * inv_b;
    out.db[a] += g;
    out_dwt_.col(a) += g * h.col(j);
    if (gh != nullptr) gh->col(j) = g * out_wt_.col(a);
  }
  out.dw = out_dwt_.transpose();
  // Hidden layers: the usual backward pass, gradients overwritten.
  for (int l = num_layers - 2; l >= 0; --l) {
    LinearT<T>& layer = layers_[l];
    MatrixX<T>& g = grads_[l + 1];
    ReluBackwardInPlace(acts_[l + 1], &g);  // acts_[l + 1] is this layer's ReLU output
    const MatrixX<T>& in = l == 0 ? x : acts_[l];
    SetWeightGrad(g, in, &dw_scratch_[l], &layer.dw);
    layer.db.setZero();
    AccumulateColumnSum(g, &layer.db);
    if (l > 0) {
      MatrixX<T>& gx = grads_[l];
      gx.resize(in.rows(), batch);
      gx.noalias() = layer.w.transpose() * g;  // (in, out) (out, B)
    }
  }
  return T(sum / double(batch));
}

template <typename T>
void MlpT<T>::CopyFrom(const MlpT& src) {
  if (layers_.empty()) {
    *this = src;  // takes the shape (and, harmlessly, src's caches and gradients)
    ZeroGrad();
    return;
  }
  if (!SameShape(src)) throw std::invalid_argument("Mlp::CopyFrom: layer sizes differ");
  for (size_t l = 0; l < layers_.size(); ++l) {
    layers_[l].w = src.layers_[l].w;  // same shape: no allocation
    layers_[l].b = src.layers_[l].b;
  }
}

template <typename T>
void MlpT<T>::Polyak(const MlpT& src, T tau) {
  if (!SameShape(src)) throw std::invalid_argument("Mlp::Polyak: layer sizes differ");
  const T keep = T(1) - tau;
  for (size_t l = 0; l < layers_.size(); ++l) {
    layers_[l].w = tau * src.layers_[l].w + keep * layers_[l].w;
    layers_[l].b = tau * src.layers_[l].b + keep * layers_[l].b;
  }
}

template <typename T>
std::vector<T> MlpT<T>::FlattenParams() const {
  std::vector<T> flat(NumParams());
  FlattenParams(flat);
  return flat;
}

template <typename T>
void MlpT<T>::FlattenParams(std::span<T> out) const {
  if (out.size() != size_t(NumParams())) {
    throw std::invalid_argument("Mlp::FlattenParams: " + std::to_string(out.size()) +
                                " slots for " + std::to_string(NumParams()) + " parameters");
  }
  T* p = out.data();
  for (const auto& layer : layers_) {
    p = std::copy_n(layer.w.data(), layer.w.size(), p);
    p = std::copy_n(layer.b.data(), layer.b.size(), p);
  }
}

namespace {
// Every layer's matrix `m` and vector `v` (w and b, or dw and db) from `flat`, in the flatten
// order; `what` names the caller in the size error.
template <typename T>
void UnflattenInto(const char* what, std::span<const T> flat, int num_params,
                   std::vector<LinearT<T>>& layers, MatrixX<T> LinearT<T>::*m,
                   VectorX<T> LinearT<T>::*v) {
  if (flat.size() != size_t(num_params)) {
    throw std::invalid_argument(std::string("Mlp::") + what + ": got " +
                                std::to_string(flat.size()) + " values for " +
                                std::to_string(num_params) + " parameters");
  }
  const T* p = flat.data();
  for (auto& layer : layers) {
    MatrixX<T>& w = layer.*m;
    VectorX<T>& b = layer.*v;
    std::copy_n(p, w.size(), w.data());
    p += w.size();
    std::copy_n(p, b.size(), b.data());
    p += b.size();
  }
}
}  // namespace

template <typename T>
void MlpT<T>::UnflattenParams(std::span<const T> flat) {
  UnflattenInto<T>("UnflattenParams", flat, NumParams(), layers_, &LinearT<T>::w, &LinearT<T>::b);
}

template <typename T>
std::vector<T> MlpT<T>::FlattenGrads() const {
  std::vector<T> flat(NumParams());
  FlattenGrads(flat);
  return flat;
}

template <typename T>
void MlpT<T>::FlattenGrads(std::span<T> out) const {
  if (out.size() != size_t(NumParams())) {
    throw std::invalid_argument("Mlp::FlattenGrads: " + std::to_string(out.size()) + " slots for " +
                                std::to_string(NumParams()) + " parameters");
  }
  T* p = out.data();
  for (const auto& layer : layers_) {
    p = std::copy_n(layer.dw.data(), layer.dw.size(), p);
    p = std::copy_n(layer.db.data(), layer.db.size(), p);
  }
}

template <typename T>
void MlpT<T>::UnflattenGrads(std::span<const T> flat) {
  UnflattenInto<T>("UnflattenGrads", flat, NumParams(), layers_, &LinearT<T>::dw, &LinearT<T>::db);
}

// ---- Losses ----
// Sums are kept in double: a float sum over a few thousand terms loses digits the tests see,
// and the loops are far cheaper than the products around them.

template <typename T>
T HuberLoss(const MatrixX<T>& pred, const MatrixX<T>& target, std::type_identity_t<T> delta,
            OutMatrix<T>* grad) {
  CheckSameShape("HuberLoss", pred, target);
  const Eigen::Index n = pred.size();
  const T inv_n = T(1) / T(n);
  if (grad != nullptr) grad->resize(pred.rows(), pred.cols());  // no-op if it aliases an input
  const T* p = pred.data();
  const T* t = target.data();
  T* g = grad != nullptr ? grad->data() : nullptr;
  double sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const T r = p[i] - t[i];
    const T a = std::abs(r);
    sum += a <= delta ? T(0.5) * r * r : delta * (a - T(0.5) * delta);
    if (g != nullptr) g[i] = std::clamp(r, -delta, delta) * inv_n;
  }
  return T(sum / double(n));
}

template <typename T>
T HuberLoss(const MatrixX<T>& q, std::span<const int> actions,
            std::type_identity_t<std::span<const T>> targets, std::type_identity_t<T> delta,
            OutMatrix<T>* grad) {
  const Eigen::Index batch = q.cols();
  if (batch == 0 || q.rows() == 0) throw std::invalid_argument("HuberLoss: empty q");
  if (actions.size() != size_t(batch) || targets.size() != size_t(batch)) {
    throw std::invalid_argument("HuberLoss: q has " + std::to_string(batch) + " samples, " +
                                std::to_string(actions.size()) + " actions, " +
                                std::to_string(targets.size()) + " targets");
  }
  if (grad == &q) throw std::invalid_argument("HuberLoss: grad aliases q");
  const int num_actions = int(q.rows());
  const T inv_b = T(1) / T(batch);
  if (grad != nullptr) {
    grad->resize(q.rows(), q.cols());
    grad->setZero();
  }
  double sum = 0;
  for (Eigen::Index j = 0; j < batch; ++j) {
    const int a = actions[j];
    if (a < 0 || a >= num_actions) {
      throw std::out_of_range("HuberLoss: action " + std::to_string(a) + " of sample " +
                              std::to_string(j) + " is outside [0, " + std::to_string(num_actions) +
                              ")");
    }
    const T r = q(a, j) - targets[j];
    const T abs_r = std::abs(r);
    sum += abs_r <= delta ? T(0.5) * r * r : delta * (abs_r - T(0.5) * delta);
    if (grad != nullptr) (*grad)(a, j) = std::clamp(r, -delta, delta) * inv_b;
  }
  return T(sum / double(batch));
}

template <typename T>
T MseLoss(const MatrixX<T>& pred, const MatrixX<T>& target, OutMatrix<T>* grad) {
  CheckSameShape("MseLoss", pred, target);
  const Eigen::Index n = pred.size();
  const T scale = T(2) / T(n);
  if (grad != nullptr) grad->resize(pred.rows(), pred.cols());
  const T* p = pred.data();
  const T* t = target.data();
  T* g = grad != nullptr ? grad->data() : nullptr;
  double sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const T r = p[i] - t[i];
    sum += r * r;
    if (g != nullptr) g[i] = scale * r;
  }
  return T(sum / double(n));
}

template <typename T>
T GaussianNllLoss(const MatrixX<T>& mean, const MatrixX<T>& log_std, const MatrixX<T>& target,
                  std::type_identity_t<T> min_log_std, std::type_identity_t<T> max_log_std,
                  OutMatrix<T>* dmean, OutMatrix<T>* dlog_std) {
  CheckSameShape("GaussianNllLoss (mean, log_std)", mean, log_std);
  CheckSameShape("GaussianNllLoss (mean, target)", mean, target);
  if (!(min_log_std <= max_log_std)) {
    throw std::invalid_argument("GaussianNllLoss: min_log_std > max_log_std");
  }
  if (dmean != nullptr && (dmean == &mean || dmean == &log_std || dmean == &target)) {
    throw std::invalid_argument("GaussianNllLoss: dmean aliases an input");
  }
  if (dlog_std != nullptr && (dlog_std == &mean || dlog_std == &log_std || dlog_std == &target)) {
    throw std::invalid_argument("GaussianNllLoss: dlog_std aliases an input");
  }
  const Eigen::Index n = mean.size();
  const T inv_n = T(1) / T(n);
  if (dmean != nullptr) dmean->resize(mean.rows(), mean.cols());
  if (dlog_std != nullptr) dlog_std->resize(mean.rows(), mean.cols());
  const T* m = mean.data();
  const T* ls = log_std.data();
  const T* t = target.data();
  T* gm = dmean != nullptr ? dmean->data() : nullptr;
  T* gs = dlog_std != nullptr ? dlog_std->data() : nullptr;
  double sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const T clamped = std::clamp(ls[i], min_log_std, max_log_std);
    const T inv_s = std::exp(-clamped);
    const T z = (t[i] - m[i]) * inv_s;  // standardised residual
    sum += T(0.5) * z * z + clamped;
    if (gm != nullptr) gm[i] = -z * inv_s * inv_n;
    if (gs != nullptr) {
      const bool inside = ls[i] >= min_log_std && ls[i] <= max_log_std;
      gs[i] = inside ? (T(1) - z * z) * inv_n : T(0);
    }
  }
  constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 log(2 pi)
  return T(sum / double(n) + kHalfLog2Pi);
}

template <typename T>
T GradNorm(const MlpT<T>& net) {
  double sum = 0;
  for (const auto& layer : net.layers()) {
    sum += double(layer.dw.squaredNorm()) + double(layer.db.squaredNorm());
  }
  return T(std::sqrt(sum));
}

template <typename T>
T ClipGradNorm(MlpT<T>& net, std::type_identity_t<T> max_norm) {
  const T norm = GradNorm(net);
  if (max_norm > T(0) && norm > max_norm) {
    const T scale = max_norm / norm;
    for (auto& layer : net.layers()) {
      layer.dw *= scale;
      layer.db *= scale;
    }
  }
  return norm;
}

// ---- Instantiations: float for the learners, double for the gradient checks ----

#define DDQ_NN_INSTANTIATE(T)                                                                  \
  template struct LinearT<T>;                                                                  \
  template class MlpT<T>;                                                                      \
  template void Relu<T>(const MatrixX<T>&, MatrixX<T>*);                                       \
  template void ReluInPlace<T>(MatrixX<T>*);                                                   \
  template void ReluBackward<T>(const MatrixX<T>&, const MatrixX<T>&, MatrixX<T>*);            \
  template void ReluBackwardInPlace<T>(const MatrixX<T>&, MatrixX<T>*);                        \
  template T HuberLoss<T>(const MatrixX<T>&, const MatrixX<T>&, T, MatrixX<T>*);               \
  template T HuberLoss<T>(const MatrixX<T>&, std::span<const int>, std::span<const T>, T,      \
                          MatrixX<T>*);                                                        \
  template T MseLoss<T>(const MatrixX<T>&, const MatrixX<T>&, MatrixX<T>*);                    \
  template T GaussianNllLoss<T>(const MatrixX<T>&, const MatrixX<T>&, const MatrixX<T>&, T, T, \
                                MatrixX<T>*, MatrixX<T>*);                                     \
  template T GradNorm<T>(const MlpT<T>&);                                                      \
  template T ClipGradNorm<T>(MlpT<T>&, T);

DDQ_NN_INSTANTIATE(float)
DDQ_NN_INSTANTIATE(double)

#undef DDQ_NN_INSTANTIATE

}  // namespace ddq::nn
