// The ONNX export against real runtimes: the model runs in onnxruntime (node, onnxruntime-node
// from tests/onnx) on 1,000 observations built as the arena builds them and must give the
// project's Q-values and greedy actions, and it passes the ONNX reference checker
// (python3-onnx). Both tools come from scripts/setup; without them the tests skip, naming the
// one that is missing (a machine that ran scripts/setup has both).
#include "model_server/onnx/onnx_export.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

#include "core/io/snapshot_io.h"
#include "core/observation/actions.h"
#include "core/observation/observation.h"
#include "core/policy/q_policy.h"
#include "ddq_onnx.pb.h"
#include "tests/proc_util.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::Proc;
using testing::ReadFile;

constexpr int kNumObs = 1000;
constexpr char kSetupHint[] = "run scripts/setup (it installs python3-onnx and onnxruntime-node)";

std::string SourcePath(const std::string& rel) { return std::string(DDQ_SOURCE_DIR) + "/" + rel; }

const std::vector<std::string>& Snapshots() {
  static const std::vector<std::string> paths = {
      SourcePath("docs/results/study60k_box/ddq_lr0.001_g0.85/final.ddq"),
      SourcePath("docs/results/service10min/best.ddq")};
  return paths;
}

// A fresh directory for one test's files, under the build tree (kept after a failure).
std::string WorkDir(const std::string& name) {
  const fs::path dir = fs::path(DDQ_BINARY_DIR) / "onnx_export_test" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

// Runs argv to completion (2 minutes at most); its exit code, with stdout and stderr.
int RunProgram(const std::vector<std::string>& argv, const std::string& dir, std::string* out,
               std::string* err) {
  Proc p(argv, dir + "/stdout.txt", dir + "/stderr.txt");
  if (!p.Wait(120)) {
    p.Signal(SIGKILL);
    p.Wait(5);
    *err = "timed out";
    return -1;
  }
  *out = p.out();
  *err = p.err();
  return p.exit_code();
}

// Fails (with the setup hint) unless `program` is an executable file or found on PATH.
bool Executable(const std::string& program) {
  if (program.find('/') != std::string::npos) return ::access(program.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  size_t begin = 0;
  while (begin <= dirs.size()) {
    const size_t end = std::min(dirs.find(':', begin), dirs.size());
    const std::string candidate = dirs.substr(begin, end - begin) + "/" + program;
    if (::access(candidate.c_str(), X_OK) == 0) return true;
    begin = end + 1;
  }
  return false;
}

// kNumObs observations (kObsDim x kNumObs, column-major), built by BuildObservation as the arena
// does: random layouts of two boxes and two obstacles, robots anywhere in the field at random
// velocities up to max_speed, random targets. Deterministic.
std::vector<float> RandomObservations(const ArenaDef& def, uint64_t seed) {
  Rng rng(seed);
  std::vector<float> obs(size_t(kObsDim) * kNumObs);
  std::vector<float> three(size_t(kObsDim) * kNumRobots);
  const float w = float(def.field_width), h = float(def.field_height);
  const float r = float(def.robot_diameter) / 2;
  auto point = [&](float margin) {
    return Vec2{float(rng.Uniform(margin, w - margin)), float(rng.Uniform(margin, h - margin))};
  };
  int filled = 0;
  while (filled < kNumObs) {
    StaticRectSet rects;
    const float box_halves[][2] = {{float(def.box_small_length), float(def.box_small_width)},
                                   {float(def.box_medium_length), float(def.box_medium_width)},
                                   {float(def.box_big_length), float(def.box_big_width)}};
    for (int k = 0; k < kNumBoxes; ++k) {
      const auto& b = box_halves[rng.Below(3)];
      rects[k] = {point(0.5f), {b[0] / 2, b[1] / 2}, float(rng.Uniform(0, std::numbers::pi))};
    }
    rects = {};
    for (int k = 0; k < 2; ++k) {  // the paper's two; the other slots absent
      rects[kNumBoxes + k] = {point(0.3f),
                              {float(def.obstacle_length) / 2, float(def.obstacle_width) / 2},
                              float(rng.Uniform(0, std::numbers::pi))};
    }
    const LidarScene scene(rects);
    std::array<Vec2, kNumRobots> pos, vel;
    std::array<Vec2, kNumTargets> targets;
    for (auto& p : pos) p = point(r);
    for (auto& v : vel) {
      const double speed = def.max_speed * std::sqrt(rng.Uniform());
      const double angle = rng.Uniform(0, 2 * std::numbers::pi);
      v = {float(speed * std::cos(angle)), float(speed * std::sin(angle))};
    }
    for (auto& t : targets) t = point(r);
    BuildObservation(def, pos, vel, targets, scene, three.data());
    const int take = std::min(kNumRobots, kNumObs - filled);
    std::copy_n(three.begin(), size_t(take) * kObsDim, obs.begin() + size_t(filled) * kObsDim);
    filled += take;
  }
  return obs;
}

std::string FloatsToBytes(const float* v, size_t n) {
  std::string bytes(4 * n, '\0');
  std::memcpy(bytes.data(), v, bytes.size());  // x86-64 and aarch64 Linux: little-endian
  return bytes;
}

onnx::ModelProto ParseModel(const std::string& bytes) {
  onnx::ModelProto model;
  EXPECT_TRUE(model.ParseFromString(bytes));
  return model;
}

std::string Metadata(const onnx::ModelProto& model, const std::string& key) {
  for (const auto& e : model.metadata_props())
    if (e.key() == key) return e.value();
  ADD_FAILURE() << "no metadata key " << key;
  return "";
}

class OnnxExportRuntime : public ::testing::TestWithParam<std::string> {};

// The exported network in onnxruntime gives the project's Q-values and greedy actions.
TEST_P(OnnxExportRuntime, MatchesProjectQValuesAndGreedyActions) {
  const std::string snapshot = GetParam();
  const std::string js = SourcePath("tests/onnx/run_onnxruntime.js");
  if (!Executable("node")) GTEST_SKIP() << "node is not on PATH: " << kSetupHint;
  if (!fs::exists(SourcePath("tests/onnx/node_modules/onnxruntime-node/package.json")))
    GTEST_SKIP() << "onnxruntime-node is not installed in tests/onnx: " << kSetupHint;

  const LoadedPolicy policy = LoadPolicy(snapshot);
  const int num_actions = policy.q.out_dim();
  const std::string dir = WorkDir(fs::path(snapshot).parent_path().filename().string());
  const std::string model_path = dir + "/model.onnx";
  WriteOnnx(policy, model_path);

  const std::vector<float> obs = RandomObservations(policy.config.arena, 20261217);
  WriteBytes(dir + "/obs.bin", FloatsToBytes(obs.data(), obs.size()));
  nn::MatrixX<float> x = Eigen::Map<const Eigen::MatrixXf>(obs.data(), kObsDim, kNumObs), q;
  policy.q.Infer(x, &q);
  std::vector<int> greedy(kNumObs);
  GreedyActions(policy.q, obs.data(), kNumObs, greedy.data());

  std::string out, err;
  const int rc =
      RunProgram({"node", js, model_path, dir + "/obs.bin", dir + "/q.bin"}, dir, &out, &err);
  ASSERT_EQ(rc, 0) << "node run_onnxruntime.js failed (" << kSetupHint << "):\n" << err << out;
  const json report = json::parse(out);
  EXPECT_EQ(report["input_names"], json::array({"obs"}));
  EXPECT_EQ(report["output_names"], json::array({"q"}));
  EXPECT_EQ(report["q_dims"], json::array({kNumObs, num_actions}));

  const std::string q_bytes = ReadFile(dir + "/q.bin");
  ASSERT_EQ(q_bytes.size(), 4u * kNumObs * num_actions);
  std::vector<float> q_ort(size_t(kNumObs) * num_actions);
  std::memcpy(q_ort.data(), q_bytes.data(), q_bytes.size());
  // The float64 forward pass of the same weights, which both float32 results approximate.
  Eigen::MatrixXd ref = x.cast<double>();
  for (size_t l = 0; l < policy.q.layers().size(); ++l) {
    const auto& layer = policy.q.layers()[l];
    ref = (layer.w.cast<double>() * ref).colwise() + layer.b.cast<double>();
    if (l + 1 < policy.q.layers().size()) ref = ref.cwiseMax(0.0);
  }
  // The magnitude each output is summed at: the same pass with |W|, |b| and |x| (no ReLU, an
  // upper bound). Float32 rounding error is proportional to it, not to |q| (Higham, 3.1):
  // an output of 0 summed from terms of 100 carries 100's rounding.
  Eigen::MatrixXd mag = x.cast<double>().cwiseAbs();
  for (const auto& layer : policy.q.layers())
    mag = (layer.w.cast<double>().cwiseAbs() * mag).colwise() + layer.b.cast<double>().cwiseAbs();
  double max_abs = 0, max_rel = 0, max_q = 0, ours_rel = 0, theirs_rel = 0;
  for (int j = 0; j < kNumObs; ++j) {
    for (int a = 0; a < num_actions; ++a) {
      const double ours = q(a, j), theirs = q_ort[size_t(j) * num_actions + a];
      const double scale = std::max(1.0, mag(a, j));
      const double d = std::fabs(theirs - ours);
      max_abs = std::max(max_abs, d);
      max_rel = std::max(max_rel, d / std::max(1.0, std::fabs(ours)));
      max_q = std::max(max_q, std::fabs(ours));
      ours_rel = std::max(ours_rel, std::fabs(ours - ref(a, j)) / scale);
      theirs_rel = std::max(theirs_rel, std::fabs(theirs - ref(a, j)) / scale);
    }
  }
  int same = 0;
  const auto& ort_actions = report["actions"];
  ASSERT_EQ(ort_actions.size(), size_t(kNumObs));
  for (int j = 0; j < kNumObs; ++j) {
    same += ort_actions[j].get<int>() == greedy[j];
    const Vec2 acc = ActionAcceleration(policy.config.arena, greedy[j]);
    EXPECT_EQ(report["accelerations"][j], json::array({acc.x, acc.y})) << "observation " << j;
  }
  std::printf(
      "%s: %d observations, |q| <= %.3f, max |q_ort - q_ddq| = %.3g (%.3g relative to "
      "max(1, |q|)); from float64: ddq %.3g, onnxruntime %.3g relative to the magnitude (up to "
      "%.0f); greedy "
      "actions equal on "
      "%d of %d (onnxruntime %s)\n",
      snapshot.c_str(), kNumObs, max_q, max_abs, max_rel, ours_rel, theirs_rel, mag.maxCoeff(),
      same, kNumObs, report["onnxruntime"].value("node", "?").c_str());
  // Each float32 result against the float64 one, relative to the magnitude it was summed at.
  // onnxruntime's MLAS and Eigen sum in different orders, with kernels each picks by the CPU's
  // instruction set, so the two differ by up to 1.5e-5 relative to |q| on an AVX-512 machine
  // (|q| near 95, where float32 values are 7.6e-6 apart) and less on AVX2. Against float64 each
  // is within a few float32 epsilons (6e-8) of the magnitude, at any instruction set; 1e-6 is
  // about 17 of them. A wrong graph (a missing bias, a transposed weight) is off by far more.
  EXPECT_LE(ours_rel, 1e-6);
  EXPECT_LE(theirs_rel, 1e-6);
  EXPECT_EQ(same, kNumObs);
}

INSTANTIATE_TEST_SUITE_P(Snapshots, OnnxExportRuntime, ::testing::ValuesIn(Snapshots()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.index == 0 ? std::string("Study60kBox")
                                                  : std::string("Service10minBest");
                         });

// The ONNX reference checker (full check, with shape inference) accepts the model, and its
// names, shapes and metadata keys are the documented ones.
TEST(OnnxExport, PassesOnnxChecker) {
  const std::string python = "/usr/bin/python3";
  if (!Executable(python)) GTEST_SKIP() << python << " is missing: " << kSetupHint;
  if (std::system("/usr/bin/python3 -c 'import onnx' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3 has no onnx module (python3-onnx): " << kSetupHint;
  for (const std::string& snapshot : Snapshots()) {
    const std::string dir =
        WorkDir("checker_" + fs::path(snapshot).parent_path().filename().string());
    WriteOnnx(LoadPolicy(snapshot), dir + "/model.onnx");
    std::string out, err;
    const int rc = RunProgram(
        {python, SourcePath("tests/onnx/check_model.py"), dir + "/model.onnx"}, dir, &out, &err);
    EXPECT_EQ(rc, 0) << "check_model.py on " << snapshot << " (" << kSetupHint << "):\n"
                     << out << err;
    std::printf("%s", out.c_str());
  }
}

// The graph itself, read back with the exporter's own schema: IR 8, opset 13, Gemm (transB=1)
// and Relu in order, obs [N, 30] -> q [N, |A|], the weights as stored.
TEST(OnnxExport, GraphIsGemmReluWithSnapshotWeights) {
  const LoadedPolicy policy = LoadPolicy(Snapshots()[0]);
  const onnx::ModelProto model = ParseModel(ExportOnnx(policy));
  EXPECT_EQ(model.ir_version(), 8);
  ASSERT_EQ(model.opset_import_size(), 1);
  EXPECT_EQ(model.opset_import(0).domain(), "");
  EXPECT_EQ(model.opset_import(0).version(), 13);
  EXPECT_EQ(model.producer_name(), "ddq");
  EXPECT_FALSE(model.producer_version().empty());
  EXPECT_EQ(uint64_t(model.model_version()), policy.snapshot.version());
  const onnx::GraphProto& g = model.graph();
  ASSERT_EQ(g.input_size(), 1);
  ASSERT_EQ(g.output_size(), 1);
  EXPECT_EQ(g.input(0).name(), "obs");
  EXPECT_EQ(g.output(0).name(), "q");
  const auto& in_shape = g.input(0).type().tensor_type().shape();
  ASSERT_EQ(in_shape.dim_size(), 2);
  EXPECT_EQ(in_shape.dim(0).dim_param(), "N");
  EXPECT_EQ(in_shape.dim(1).dim_value(), kObsDim);
  const auto& out_shape = g.output(0).type().tensor_type().shape();
  ASSERT_EQ(out_shape.dim_size(), 2);
  EXPECT_EQ(out_shape.dim(0).dim_param(), "N");
  EXPECT_EQ(out_shape.dim(1).dim_value(), policy.config.arena.NumActions());

  const auto& layers = policy.q.layers();
  ASSERT_EQ(g.node_size(), int(2 * layers.size() - 1));
  ASSERT_EQ(g.initializer_size(), int(2 * layers.size()));
  for (size_t l = 0; l < layers.size(); ++l) {
    const onnx::NodeProto& gemm = g.node(int(2 * l));
    EXPECT_EQ(gemm.op_type(), "Gemm");
    ASSERT_EQ(gemm.attribute_size(), 1);
    EXPECT_EQ(gemm.attribute(0).name(), "transB");
    EXPECT_EQ(gemm.attribute(0).i(), 1);
    if (l + 1 < layers.size()) {
      EXPECT_EQ(g.node(int(2 * l + 1)).op_type(), "Relu");
    }
    const onnx::TensorProto& w = g.initializer(int(2 * l));
    EXPECT_EQ(w.name(), "q." + std::to_string(l) + ".weight");
    ASSERT_EQ(w.dims_size(), 2);
    EXPECT_EQ(w.dims(0), layers[l].out());
    EXPECT_EQ(w.dims(1), layers[l].in());
    ASSERT_EQ(w.raw_data().size(), 4u * layers[l].w.size());
    std::vector<float> wv(size_t(layers[l].w.size()));
    std::memcpy(wv.data(), w.raw_data().data(), w.raw_data().size());
    for (int r = 0; r < layers[l].out(); ++r)
      for (int c = 0; c < layers[l].in(); ++c)
        ASSERT_EQ(wv[size_t(r) * layers[l].in() + c], layers[l].w(r, c)) << w.name();
  }
}

// The action table in the metadata is ActionAcceleration for every action, exactly.
TEST(OnnxExport, MetadataActionTableIsActionAcceleration) {
  for (const std::string& snapshot : Snapshots()) {
    const LoadedPolicy policy = LoadPolicy(snapshot);
    const ArenaDef& def = policy.config.arena;
    const onnx::ModelProto model = ParseModel(ExportOnnx(policy));
    const json actions = json::parse(Metadata(model, "ddq.actions"));
    ASSERT_EQ(actions.size(), size_t(def.NumActions())) << snapshot;
    for (int a = 0; a < def.NumActions(); ++a) {
      const Vec2 acc = ActionAcceleration(def, a);
      EXPECT_EQ(actions[a][0].get<float>(), acc.x) << snapshot << " action " << a;
      EXPECT_EQ(actions[a][1].get<float>(), acc.y) << snapshot << " action " << a;
    }
  }
}

// The rest of the metadata: the observation scales, the provenance and the payload checksum the
// snapshot's envelope records.
TEST(OnnxExport, MetadataDescribesObservationAndProvenance) {
  const std::string snapshot = Snapshots()[1];
  const LoadedPolicy policy = LoadPolicy(snapshot);
  const ArenaDef& def = policy.config.arena;
  const onnx::ModelProto model = ParseModel(ExportOnnx(policy));
  const json o = json::parse(Metadata(model, "ddq.observation"));
  EXPECT_EQ(o["dim"], kObsDim);
  EXPECT_EQ(o["position_scale"], def.position_scale);
  EXPECT_EQ(o["velocity_scale"], def.max_speed);
  EXPECT_EQ(o["lidar_range"], def.lidar_range);
  EXPECT_EQ(o["field_centre"], json::array({def.field_width / 2, def.field_height / 2}));
  const int offsets[] = {obs::kP, obs::kV, obs::kG, obs::kR, obs::kL};
  ASSERT_EQ(o["layout"].size(), 5u);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(o["layout"][k]["offset"], offsets[k]);
  EXPECT_EQ(Metadata(model, "ddq.policy_version"), std::to_string(policy.snapshot.version()));
  EXPECT_EQ(Metadata(model, "ddq.episodes"), std::to_string(policy.snapshot.episodes()));
  EXPECT_EQ(Metadata(model, "ddq.algorithm"), policy.snapshot.algorithm());
  EXPECT_EQ(Metadata(model, "ddq.snapshot_sha256"),
            ToHex(Sha256(ReadEnvelope(snapshot, kSnapshotKind))));
  if (policy.snapshot.has_eval()) {
    const json eval = json::parse(Metadata(model, "ddq.eval"));
    EXPECT_EQ(eval["achievement_rate"], policy.snapshot.eval().achievement_rate());
  }
}

// A corrupt or truncated snapshot is refused with an error naming the file; a model that cannot
// be written names the path and leaves no temporary behind.
TEST(OnnxExport, RefusesBadInputNamingTheFile) {
  const std::string dir = WorkDir("bad_input");
  const std::string good = ReadFile(Snapshots()[0]);
  std::string corrupt = good;
  corrupt[corrupt.size() / 2] ^= 0x5a;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {dir + "/corrupt.ddq", corrupt},
      {dir + "/truncated.ddq", good.substr(0, good.size() / 3)},
      {dir + "/garbage.ddq", "this is not a snapshot"}};
  for (const auto& [path, bytes] : cases) {
    WriteBytes(path, bytes);
    try {
      WriteOnnx(LoadPolicy(path), dir + "/never.onnx");
      ADD_FAILURE() << path << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(fs::exists(dir + "/never.onnx"));

  const LoadedPolicy policy = LoadPolicy(Snapshots()[0]);
  const std::string unwritable = dir + "/no/such/dir/model.onnx";
  try {
    WriteOnnx(policy, unwritable);
    ADD_FAILURE() << unwritable << " was written";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(unwritable), std::string::npos) << e.what();
  }
  // A successful write replaces the old file and leaves only the model in the directory.
  const std::string path = dir + "/out/model.onnx";
  fs::create_directories(dir + "/out");
  WriteBytes(path, "old");
  WriteOnnx(policy, path);
  EXPECT_EQ(ReadFile(path), ExportOnnx(policy));
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir + "/out")) ++files;
  EXPECT_EQ(files, 1);
}

// A network that does not fit its config is refused rather than exported wrong.
TEST(OnnxExport, RefusesNetworkThatDoesNotFitItsConfig) {
  LoadedPolicy policy = LoadPolicy(Snapshots()[0]);
  policy.config.arena.action_directions += 1;
  EXPECT_THROW(ExportOnnx(policy), std::invalid_argument);
}

}  // namespace
}  // namespace ddq
