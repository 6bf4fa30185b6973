// The network types declared, for headers that only name them (a pointer, a reference, a
// parameter); a file that builds, runs or copies one includes core/nn/nn.h (and Eigen with it).
#pragma once

namespace ddq::nn {

template <typename T>
class MlpT;
using Mlp = MlpT<float>;

}  // namespace ddq::nn
