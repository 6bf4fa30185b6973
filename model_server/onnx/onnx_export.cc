#include "model_server/onnx/onnx_export.h"

#include <bit>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/io/files.h"
#include "core/io/sha256.h"
#include "core/observation/actions.h"
#include "core/observation/observation.h"
#include "core/task/metrics.h"
#include "ddq_onnx.pb.h"

#ifndef DDQ_PROJECT_VERSION
#define DDQ_PROJECT_VERSION "unknown"
#endif

namespace ddq {
namespace {

using nlohmann::json;

constexpr int64_t kIrVersion = 8;
constexpr int64_t kOpsetVersion = 13;
constexpr char kInputName[] = "obs";
constexpr char kOutputName[] = "q";
constexpr char kBatchDim[] = "N";

// float32 values as little-endian bytes, whatever the host's byte order.
void AppendFloatsLe(const float* v, size_t n, std::string* out) {
  out->reserve(out->size() + 4 * n);
  for (size_t k = 0; k < n; ++k) {
    const uint32_t u = std::bit_cast<uint32_t>(v[k]);
    for (int b = 0; b < 4; ++b) out->push_back(char((u >> (8 * b)) & 0xff));
  }
}

void AddFloatInitializer(const std::string& name, const std::vector<int64_t>& dims,
                         const std::vector<float>& values, onnx::GraphProto* graph) {
  onnx::TensorProto* t = graph->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (int64_t d : dims) t->add_dims(d);
  AppendFloatsLe(values.data(), values.size(), t->mutable_raw_data());
}

// A float tensor value [N, width] with N symbolic.
void SetBatchTensorType(const std::string& name, int64_t width, const std::string& doc,
                        onnx::ValueInfoProto* v) {
  v->set_name(name);
  v->set_doc_string(doc);
  onnx::TypeProto::Tensor* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  onnx::TensorShapeProto* shape = t->mutable_shape();
  shape->add_dim()->set_dim_param(kBatchDim);
  shape->add_dim()->set_dim_value(width);
}

onnx::NodeProto* AddNode(const std::string& op, const std::string& name,
                         const std::vector<std::string>& inputs, const std::string& output,
                         onnx::GraphProto* graph) {
  onnx::NodeProto* n = graph->add_node();
  n->set_op_type(op);
  n->set_name(name);
  n->set_domain("");
  for (const auto& in : inputs) n->add_input(in);
  n->add_output(output);
  return n;
}

void AddIntAttribute(const std::string& name, int64_t value, onnx::NodeProto* node) {
  onnx::AttributeProto* a = node->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INT);
  a->set_i(value);
}

void AddMetadata(const std::string& key, const std::string& value, onnx::ModelProto* model) {
  onnx::StringStringEntryProto* e = model->add_metadata_props();
  e->set_key(key);
  e->set_value(value);
}

json ActionsJson(const ArenaDef& def) {
  json actions = json::array();
  for (int a = 0; a < def.NumActions(); ++a) {
    const Vec2 acc = ActionAcceleration(def, a);
    actions.push_back({acc.x, acc.y});
  }
  return actions;
}

json ObservationJson(const ArenaDef& def) {
  const double cx = def.field_width / 2, cy = def.field_height / 2;
  auto block = [](const char* name, int offset, int size, const char* divisor, double value,
                  const char* meaning) {
    return json{{"name", name},       {"offset", offset},   {"size", size},
                {"divisor", divisor}, {"divide_by", value}, {"meaning", meaning}};
  };
  json layout = json::array({
      block("P", obs::kP, 2, "position_scale", def.position_scale,
            "own position (x, y): (p - field_centre) / position_scale, p in metres from the "
            "field's lower-left corner"),
      block("V", obs::kV, 2, "velocity_scale", def.max_speed,
            "own commanded (filtered) velocity (vx, vy): v / velocity_scale, v in m/s"),
      block("G", obs::kG, 2 * kNumTargets, "position_scale", def.position_scale,
            "the 3 targets relative to the robot, (t - p) / position_scale as (x, y) pairs; "
            "target_order 'assigned': the robot's own least-cost target first, then the others "
            "in index order; 'index': targets 0, 1, 2"),
      block("R", obs::kR, 2 * (kNumRobots - 1), "position_scale", def.position_scale,
            "the 2 other robots relative to the robot, (r - p) / position_scale as (x, y) pairs, "
            "in robot index order"),
      block("L", obs::kL, kNumLidarRays, "lidar_range", def.lidar_range,
            "lidar: min(distance, lidar_range) / lidar_range in [0, 1] to the nearest wall, box "
            "or obstacle (robots are transparent), ray k at angle 2 pi k / 16 from +x"),
  });
  return {{"dim", kObsDim},
          {"layout", layout},
          {"position_scale", def.position_scale},
          {"velocity_scale", def.max_speed},
          {"max_speed", def.max_speed},
          {"lidar_range", def.lidar_range},
          {"lidar_rays", kNumLidarRays},
          {"field_width", def.field_width},
          {"field_height", def.field_height},
          {"field_centre", {cx, cy}},
          {"target_order", Name(def.target_order)},
          {"units", "metres, seconds, radians; the world frame has x along field_width"}};
}

json DynamicsJson(const ArenaDef& def) {
  return {{"decision_dt", def.decision_dt},
          {"damping", def.damping},
          {"max_speed", def.max_speed},
          {"lowpass_time_constant", def.lowpass_time_constant},
          {"velocity_model",
           "raw = max(0, 1 - damping dt) v + dt a; clamp |raw| to max_speed; "
           "v' = v + (1 - exp(-dt / lowpass_time_constant)) (raw - v) (alpha 1 when the "
           "constant is 0); the robot drives at v' for decision_dt"}};
}

// The metrics by the names `ddq eval --json` uses (EvalMetricFields, the one list of them).
json EvalJson(const pb::EvalMetrics& proto) {
  const EvalMetrics m = EvalFromProto(proto);
  json j = {{"episodes", m.episodes}};
  for (const EvalMetricField& f : EvalMetricFields()) j[f.name] = m.*f.field;
  return j;
}

}  // namespace

std::string ExportOnnx(const LoadedPolicy& policy) {
  const ArenaDef& def = policy.config.arena;
  const nn::Mlp& q = policy.q;
  const auto& layers = q.layers();
  if (layers.empty() || q.in_dim() != kObsDim || q.out_dim() != def.NumActions()) {
    throw std::invalid_argument("ExportOnnx: the Q-network (" + std::to_string(q.in_dim()) +
                                " inputs, " + std::to_string(q.out_dim()) +
                                " outputs) does not fit its config (" + std::to_string(kObsDim) +
                                " inputs, " + std::to_string(def.NumActions()) + " actions)");
  }
  const pb::Snapshot& snap = policy.snapshot;

  onnx::ModelProto model;
  model.set_ir_version(kIrVersion);
  onnx::OperatorSetIdProto* opset = model.add_opset_import();
  opset->set_domain("");
  opset->set_version(kOpsetVersion);
  model.set_producer_name("ddq");
  model.set_producer_version(DDQ_PROJECT_VERSION);
  // model_version is int64; a policy version past its range is only in the metadata.
  if (snap.version() <= uint64_t(std::numeric_limits<int64_t>::max())) {
    model.set_model_version(int64_t(snap.version()));
  }
  model.set_doc_string(
      "ddq Q-network (" + snap.algorithm() + ", policy version " + std::to_string(snap.version()) +
      "): obs [N, 30] -> q [N, " + std::to_string(q.out_dim()) +
      "]; the greedy action is argmax over each row of q. metadata_props: ddq.actions is each "
      "action's acceleration (m/s^2), ddq.observation how to build obs.");

  onnx::GraphProto* graph = model.mutable_graph();
  graph->set_name("ddq_q_network");
  graph->set_doc_string("Gemm (transB=1) and Relu layers of the ddq Q-network");
  SetBatchTensorType(kInputName, kObsDim, "one robot's observation per row (ddq.observation)",
                     graph->add_input());
  SetBatchTensorType(kOutputName, q.out_dim(),
                     "Q-value of each action (ddq.actions) per row; act with the argmax",
                     graph->add_output());

  std::string x = kInputName;
  for (size_t l = 0; l < layers.size(); ++l) {
    const nn::Linear& layer = layers[l];
    const std::string prefix = "q." + std::to_string(l);
    std::vector<float> w;
    w.reserve(size_t(layer.w.size()));
    for (Eigen::Index r = 0; r < layer.w.rows(); ++r)  // row-major (out, in)
      for (Eigen::Index c = 0; c < layer.w.cols(); ++c) w.push_back(layer.w(r, c));
    const std::vector<float> b(layer.b.data(), layer.b.data() + layer.b.size());
    AddFloatInitializer(prefix + ".weight", {layer.out(), layer.in()}, w, graph);
    AddFloatInitializer(prefix + ".bias", {layer.out()}, b, graph);

    const bool last = l + 1 == layers.size();
    const std::string y = last ? std::string(kOutputName) : prefix + ".gemm";
    onnx::NodeProto* gemm =
        AddNode("Gemm", prefix + ".gemm", {x, prefix + ".weight", prefix + ".bias"}, y, graph);
    AddIntAttribute("transB", 1, gemm);
    if (!last) {
      const std::string h = prefix + ".relu";
      AddNode("Relu", h, {y}, h, graph);
      x = h;
    }
  }

  json sizes = json::array();
  for (int s : q.sizes()) sizes.push_back(s);
  AddMetadata("ddq.actions", ActionsJson(def).dump(), &model);
  AddMetadata("ddq.action_set",
              json{{"num_actions", def.NumActions()},
                   {"directions", def.action_directions},
                   {"magnitudes", def.action_magnitudes},
                   {"acceleration", def.acceleration},
                   {"meaning",
                    "action 0 is zero acceleration; 1..directions the outer ring at "
                    "acceleration, then each ring inwards at acceleration * k / magnitudes; "
                    "direction d at angle 2 pi d / directions from +x"}}
                  .dump(),
              &model);
  AddMetadata("ddq.observation", ObservationJson(def).dump(), &model);
  AddMetadata("ddq.dynamics", DynamicsJson(def).dump(), &model);
  AddMetadata("ddq.layers", sizes.dump(), &model);
  AddMetadata("ddq.policy_version", std::to_string(snap.version()), &model);
  AddMetadata("ddq.updates", std::to_string(snap.updates()), &model);
  AddMetadata("ddq.env_steps", std::to_string(snap.env_steps()), &model);
  AddMetadata("ddq.episodes", std::to_string(snap.episodes()), &model);
  AddMetadata("ddq.algorithm", snap.algorithm(), &model);
  std::string snap_bytes;
  if (!snap.SerializeToString(&snap_bytes))
    throw std::runtime_error("ExportOnnx: the snapshot could not be serialized");
  AddMetadata("ddq.snapshot_sha256", ToHex(Sha256(snap_bytes)), &model);
  if (snap.has_eval()) AddMetadata("ddq.eval", EvalJson(snap.eval()).dump(), &model);
  AddMetadata("ddq.config_yaml", snap.config_yaml(), &model);

  std::string bytes;
  if (!model.SerializeToString(&bytes)) {
    throw std::runtime_error("ExportOnnx: the ONNX model could not be serialized");
  }
  return bytes;
}

void WriteOnnx(const LoadedPolicy& policy, const std::string& path) {
  const std::string bytes = ExportOnnx(policy);
  WriteFileAtomic(path, {bytes});  // SnapshotError (a std::runtime_error) names the path
}

}  // namespace ddq
