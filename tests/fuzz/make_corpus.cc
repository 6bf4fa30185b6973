// fuzz_make_corpus OUT_DIR: writes the fuzz targets' seed inputs, OUT_DIR/<target>/<name>, from
// the code as it is now: samples serialized by the generated types (so a field added to an IDL
// gives new seeds, not stale byte offsets), a policy snapshot and a checkpoint of the small run,
// the committed layouts and configs, and requests for every model-server route. scripts/fuzz
// runs it before each run; tests/fuzz/corpus/ holds its output as committed (docs/FUZZING.md).
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "BoolPubSubTypes.h"
#include "BridgeStatusPubSubTypes.h"
#include "LayoutPubSubTypes.h"
#include "PosePubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "RobotStatusPubSubTypes.h"
#include "TwistPubSubTypes.h"
#include "core/dds/codec.h"
#include "core/dds/wire_check.h"
#include "core/io/snapshot_io.h"
#include "core/policy/policy.h"
#include "core/policy/q_policy.h"
#include "core/sim/layout_file.h"
#include "learner/trainer.h"
#include "tests/fuzz/fuzz_common.h"
#include "trainingPubSubTypes.h"

namespace ddq::fuzz {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Out {
 public:
  explicit Out(fs::path root) : root_(std::move(root)) {}
  void Put(const std::string& target, const std::string& name, uint8_t first,
           const std::string& bytes) {
    Put(target, name, std::string(1, char(first)) + bytes);
  }
  void Put(const std::string& target, const std::string& name, const std::string& bytes) {
    fs::create_directories(root_ / target);
    std::ofstream(root_ / target / name, std::ios::binary) << bytes;
    ++files_;
  }
  int files() const { return files_; }

 private:
  fs::path root_;
  int files_ = 0;
};

template <class PST, class T>
std::string Cdr(const T& sample) {
  PST type;
  T copy = sample;
  eprosima::fastrtps::rtps::SerializedPayload_t p(type.getSerializedSizeProvider(&copy)());
  if (!type.serialize(&copy, &p)) throw std::runtime_error("cannot serialize a seed");
  return std::string(reinterpret_cast<const char*>(p.data), p.length);
}

template <class PST, class T>
void PutCdr(Out& out, CdrType type, const std::string& variant, const T& sample) {
  out.Put("fuzz_cdr", std::string(kCdrTypeNames[type]) + variant, uint8_t(type), Cdr<PST>(sample));
}

void CdrSeeds(Out& out, const Layout& layout) {
  const ArenaDef arena = DefaultArenaDef();
  const StaticRectSet rects = [&] {
    StaticRectSet r{};
    for (size_t b = 0; b < size_t(kNumBoxes); ++b) r[b] = layout.boxes[b];
    for (size_t k = 0; k < size_t(kMaxObstacles); ++k)
      r[size_t(kNumBoxes) + k] = layout.obstacles[k];
    return r;
  }();
  // Three transitions of one episode.
  ExperienceBatch batch;
  batch.actor_id = 1;
  batch.sequence = 7;
  batch.policy_version = 3;
  batch.layouts.push_back(rects);
  for (int t = 0; t < 3; ++t) {
    for (int k = 0; k < kObsDim; ++k) {
      batch.obs.push_back(0.01f * float(k + t));
      batch.next_obs.push_back(0.01f * float(k + t + 1));
    }
    batch.action.push_back(t % arena.NumActions());
    batch.reward.push_back(-0.5f * float(t));
    batch.terminal.push_back(t == 2 ? 1 : 0);
    batch.layout.push_back(0);
  }
  wire::TransitionBatch tb;
  EncodeBatch(batch, &tb);
  PutCdr<wire::TransitionBatchPubSubType>(out, kTransitionBatch, "", tb);

  // Weights of the default network (what an actor expects) and of a small one (what the
  // target checks against its own shape).
  for (const auto& [name, sizes] : {std::pair<std::string, std::vector<int>>{
                                        "-default", QLayerSizes(LearnerDef(), arena.NumActions())},
                                    {"-small", {kObsDim, 4, arena.NumActions()}}}) {
    Rng rng(5);
    const nn::Mlp net(sizes, rng);
    wire::Weights w;
    WeightsFromMlp(net, 12, 34, &w);
    PutCdr<wire::WeightsPubSubType>(out, kWeights, name, w);
  }

  EpisodeReport e;
  e.actor_id = 1;
  e.arena_id = 2;
  e.episode = 9;
  e.policy_version = 3;
  e.epsilon = 0.3;
  e.stats.total_reward = -42;
  e.stats.achieved = true;
  e.stats.agent_collisions = 1;
  e.stats.object_collisions = 2;
  wire::EpisodeStats es;
  EncodeEpisode(e, &es);
  PutCdr<wire::EpisodeStatsPubSubType>(out, kEpisodeStats, "", es);

  wire::LearnerStatus s;
  s.status_seq(5);
  s.state(wire::LEARNER_TRAINING);
  s.policy_version(3);
  s.episodes(100);
  s.episode_budget(1000);
  s.q_updates(500);
  s.mean_reward(-50);
  s.achievement_rate(0.25);
  s.eval_episode(100);
  s.eval_metrics(std::vector<double>(4, 0.5));
  PutCdr<wire::LearnerStatusPubSubType>(out, kLearnerStatus, "", s);

  std_msgs::msg::Bool b;
  b.data(true);
  PutCdr<std_msgs::msg::BoolPubSubType>(out, kBool, "", b);

  geometry_msgs::msg::Twist tw;
  tw.linear().x(0.1);
  tw.linear().y(-0.05);
  tw.angular().z(0.2);
  PutCdr<geometry_msgs::msg::TwistPubSubType>(out, kTwist, "", tw);

  geometry_msgs::msg::PoseStamped ps;
  ps.header().frame_id("field");
  ps.header().stamp().sec(1700000000);
  ps.pose().position().x(layout.starts[0].x);
  ps.pose().position().y(layout.starts[0].y);
  ps.pose().orientation().z(0.38268343236);  // 45 degrees about z
  ps.pose().orientation().w(0.92387953251);
  PutCdr<geometry_msgs::msg::PosePubSubType>(out, kPose, "", ps.pose());
  PutCdr<geometry_msgs::msg::PoseStampedPubSubType>(out, kPoseStamped, "", ps);

  ddq_msgs::msg::Layout lm;
  lm.header().frame_id("field");
  lm.field_width(arena.field_width);
  lm.field_height(arena.field_height);
  auto rect = [](const Obb& o) {
    ddq_msgs::msg::Rect r;
    r.center_x(o.center.x);
    r.center_y(o.center.y);
    r.length(2 * o.half.x);
    r.width(2 * o.half.y);
    r.angle(o.angle);
    return r;
  };
  for (size_t k = 0; k < size_t(kNumBoxes); ++k) lm.boxes()[k] = rect(layout.boxes[k]);
  for (const Obb& o : layout.obstacles)
    if (Present(o)) lm.obstacles().push_back(rect(o));
  for (size_t k = 0; k < size_t(kNumTargets); ++k) {
    lm.starts()[k].x(layout.starts[k].x);
    lm.starts()[k].y(layout.starts[k].y);
    lm.targets()[k].x(layout.targets[k].x);
    lm.targets()[k].y(layout.targets[k].y);
  }
  PutCdr<ddq_msgs::msg::LayoutPubSubType>(out, kLayout, "", lm);

  ddq_msgs::msg::RobotStatus rs;
  rs.name("robot0");
  rs.state(0);
  rs.enabled(true);
  rs.pose_age(0.02);
  rs.command(tw);
  PutCdr<ddq_msgs::msg::RobotStatusPubSubType>(out, kRobotStatus, "", rs);
  ddq_msgs::msg::BridgeStatus bs;
  bs.policy_source("file");
  bs.policy_version(3);
  bs.policy_sha256(std::string(64, 'a'));
  bs.policy_valid(true);
  bs.robots({rs, rs, rs});
  PutCdr<ddq_msgs::msg::BridgeStatusPubSubType>(out, kBridgeStatus, "", bs);
}

void FileSeeds(Out& out, const fs::path& source) {
  const DdqConfig cfg = SmallRunConfig();
  Rng rng(3);
  const nn::Mlp q(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  const std::string snapshot = PolicySnapshotBytes(cfg, q, 7, "fuzz-run");
  out.Put("fuzz_snapshot", "small-policy", kEnvelope, snapshot);
  out.Put("fuzz_snapshot", "small-policy-payload", kPayload,
          ParseEnvelope(snapshot, kSnapshotKind, "seed"));
  // A real trained policy of the default network, with its evaluation and world model.
  out.Put("fuzz_snapshot", "service10min-best", kEnvelope,
          Slurp(source / "docs/results/service10min/best.ddq"));

  // A checkpoint of the small run after enough steps to learn, with its replay.
  SyncTrainer trainer(cfg, "");
  for (int k = 0; k < 40; ++k) trainer.Step();
  std::string payload;
  if (!trainer.MakeCheckpoint().SerializeToString(&payload))
    throw std::runtime_error("cannot serialize the seed checkpoint");
  out.Put("fuzz_checkpoint", "small-run", kEnvelope, BuildEnvelope(kCheckpointKind, payload));
  out.Put("fuzz_checkpoint", "small-run-payload", kPayload, payload);
  out.Put("fuzz_checkpoint", "snapshot-not-checkpoint", kEnvelope, snapshot);
}

void YamlSeeds(Out& out, const fs::path& source) {
  for (const auto& entry : fs::directory_iterator(source / "configs/layouts"))
    out.Put("fuzz_yaml", "layout-" + entry.path().stem().string(), kLayoutYaml,
            Slurp(entry.path()));
  out.Put("fuzz_yaml", "layout-single", kLayoutYaml,
          "boxes:\n"
          "  - {size: [0.87, 0.575], center: [0.95, 2.00], angle_deg: 15}\n"
          "  - {size: [0.58, 0.43], center: [3.10, 1.20], angle_deg: -30}\n"
          "obstacles:\n"
          "  - {size: [0.30, 0.15], center: [1.90, 1.05], angle_deg: 90}\n"
          "  - {size: [0.30, 0.15], center: [2.10, 2.10], angle_deg: 90}\n");
  for (const auto& entry : fs::directory_iterator(source / "configs"))
    if (entry.path().extension() == ".yaml")
      out.Put("fuzz_yaml", "config-" + entry.path().stem().string(), kConfigYaml,
              Slurp(entry.path()));
  out.Put("fuzz_yaml", "config-resolved", kConfigYaml, ConfigToYaml(SmallRunConfig()));
  out.Put("fuzz_yaml", "config-stored-2026-12-12", kConfigYaml,
          Slurp(source / "tests/data/stored_config_2026-12-12.yaml"));
  std::string sets;
  for (const std::string& s : SmallRunSets()) sets += s + "\n";
  sets += "learner.algorithm=dqn\narena.start_noise=0.05\n";
  out.Put("fuzz_yaml", "sets", 2, sets);
}

void HttpSeeds(Out& out) {
  auto get = [&](const std::string& name, const std::string& target, const std::string& extra) {
    out.Put("fuzz_http", name,
            "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + extra + "\r\n");
  };
  get("healthz", "/healthz", "");
  get("metrics", "/metrics", "");
  get("list", "/v1/snapshots?offset=0&limit=10", "");
  get("latest-range", "/v1/snapshots/latest", "Range: bytes=0-99,200-\r\n");
  get("best-etag", "/v1/snapshots/best", "If-None-Match: W/\"abc\", \"def\"\r\n");
  get("meta", "/v1/snapshots/1/meta", "");
  get("onnx", "/v1/snapshots/2/onnx", "");
  get("traversal", "/v1/snapshots/%2e%2e/meta", "");
  const DdqConfig cfg = SmallRunConfig();
  Rng rng(4);
  const nn::Mlp q(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  const std::string body = PolicySnapshotBytes(cfg, q, 9, "fuzz-push");
  out.Put("fuzz_http", "push",
          "POST /v1/snapshots?pin=1 HTTP/1.1\r\nHost: 127.0.0.1\r\n"
          "Authorization: Bearer push-secret\r\nContent-Type: application/octet-stream\r\n"
          "Content-Length: " +
              std::to_string(body.size()) + "\r\n\r\n" + body);
  out.Put("fuzz_http", "pin",
          "POST /v1/snapshots/1/pin HTTP/1.1\r\nHost: 127.0.0.1\r\n"
          "Authorization: Bearer push-secret\r\nContent-Length: 0\r\n\r\n");
  out.Put("fuzz_http", "unpin",
          "DELETE /v1/snapshots/2/pin HTTP/1.1\r\nHost: 127.0.0.1\r\n"
          "Authorization: Bearer wrong\r\n\r\n");
}

}  // namespace
}  // namespace ddq::fuzz

int main(int argc, char** argv) {
  using namespace ddq;
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_corpus OUT_DIR\n";
    return 2;
  }
  const std::filesystem::path source = DDQ_SOURCE_DIR;
  fuzz::Out out(argv[1]);
  const std::vector<NamedLayout> layouts =
      LoadLayouts(DefaultArenaDef(), (source / "configs/layouts/paper.yaml").string());
  fuzz::CdrSeeds(out, layouts.front().layout);
  fuzz::FileSeeds(out, source);
  fuzz::YamlSeeds(out, source);
  fuzz::HttpSeeds(out);
  std::cerr << "fuzz_make_corpus: " << out.files() << " seeds in " << argv[1] << "\n";
  return 0;
}
