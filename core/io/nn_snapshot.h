// Networks <-> snapshot tensors. Tensor names are "<prefix>.<layer>.weight" with shape
// (out, in), row-major data, and "<prefix>.<layer>.bias" with shape (out).
#pragma once

#include <string>
#include <vector>

#include "core/io/snapshot_io.h"
#include "core/nn/nn.h"
#include "snapshot.pb.h"

namespace ddq {

void MlpToTensors(const nn::Mlp& net, const std::string& prefix,
                  google::protobuf::RepeatedPtrField<pb::Tensor>* out);
// The shapes an Mlp of `sizes` has in a snapshot.
std::vector<LayerShape> MlpTensorShapes(const std::vector<int>& sizes, const std::string& prefix);
// Checks the tensors against `sizes` (CheckTensors: names, shapes, finite values), then builds
// the network. Throws SnapshotError naming `origin` on any mismatch.
nn::Mlp MlpFromTensors(const google::protobuf::RepeatedPtrField<pb::Tensor>& tensors,
                       const std::vector<int>& sizes, const std::string& prefix,
                       const std::string& origin);

}  // namespace ddq
