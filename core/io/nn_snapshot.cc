#include "core/io/nn_snapshot.h"

namespace ddq {

void MlpToTensors(const nn::Mlp& net, const std::string& prefix,
                  google::protobuf::RepeatedPtrField<pb::Tensor>* out) {
  for (size_t l = 0; l < net.layers().size(); ++l) {
    const nn::Linear& layer = net.layers()[l];
    pb::Tensor* w = out->Add();
    w->set_name(prefix + "." + std::to_string(l) + ".weight");
    w->add_shape(layer.w.rows());
    w->add_shape(layer.w.cols());
    for (Eigen::Index r = 0; r < layer.w.rows(); ++r)
      for (Eigen::Index c = 0; c < layer.w.cols(); ++c) w->add_data(layer.w(r, c));
    pb::Tensor* b = out->Add();
    b->set_name(prefix + "." + std::to_string(l) + ".bias");
    b->add_shape(layer.b.size());
    for (Eigen::Index r = 0; r < layer.b.size(); ++r) b->add_data(layer.b(r));
  }
}

std::vector<LayerShape> MlpTensorShapes(const std::vector<int>& sizes, const std::string& prefix) {
  std::vector<LayerShape> shapes;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    shapes.push_back({prefix + "." + std::to_string(l) + ".weight", {sizes[l + 1], sizes[l]}});
    shapes.push_back({prefix + "." + std::to_string(l) + ".bias", {sizes[l + 1]}});
  }
  return shapes;
}

nn::Mlp MlpFromTensors(const google::protobuf::RepeatedPtrField<pb::Tensor>& tensors,
                       const std::vector<int>& sizes, const std::string& prefix,
                       const std::string& origin) {
  CheckTensors(tensors, MlpTensorShapes(sizes, prefix), origin);
  Rng unused(0);
  nn::Mlp net(sizes, unused);
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    nn::Linear& layer = net.layers()[l];
    const pb::Tensor& w = tensors.Get(int(2 * l));
    const pb::Tensor& b = tensors.Get(int(2 * l + 1));
    int k = 0;
    for (Eigen::Index r = 0; r < layer.w.rows(); ++r)
      for (Eigen::Index c = 0; c < layer.w.cols(); ++c) layer.w(r, c) = w.data(k++);
    for (Eigen::Index r = 0; r < layer.b.size(); ++r) layer.b(r) = b.data(int(r));
  }
  return net;
}

}  // namespace ddq
