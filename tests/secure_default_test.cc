// Secure by default (docs/SECURITY.md): a `ddq train` started as a user starts it, with no
// security options, against a peer on its DDS domain that has no certificate. The peer joins
// first and listens, writes a finished status before the learner starts (what used to keep a
// learner from starting), and then, with the run's ids in hand (read from run.json, as if it
// had watched a plaintext run), writes every 20 ms what took a run over before: look-alike
// weights five minutes ahead with a valid checksum, finished statuses, achieved episodes and
// transition batches. The run reaches its budget, nothing the peer wrote reached a reader,
// the peer read nothing, and the policy is as good as an undisturbed run's on the same seed.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "TwistPubSubTypes.h"
#include "core/base/rng.h"
#include "core/config/run_config.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/policy/q_policy.h"
#include "proc_util.h"
#include "trainingPubSubTypes.h"
#include "wire_samples.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using testing::DdqBinary;
using testing::Proc;

#if defined(DDQ_ASAN)
constexpr double kSlow = 5.0;  // sanitizer builds run several times slower
#else
constexpr double kSlow = 1.0;
#endif

uint64_t WallMillis() {
  return uint64_t(std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count());
}

// A default `ddq train` of 400 episodes on `domain`: no dds.* security setting at all.
std::vector<std::string> DefaultTrain(const std::string& out, int domain) {
  return {DdqBinary(),
          "train",
          "--out",
          out,
          "--actors",
          "2",
          "--json",
          "--no-model-server",
          "--set",
          "dds.domain=" + std::to_string(domain),
          "run.arenas=4",
          "learner.learning_starts=500",
          "learner.planning_steps=1",
          "train.eval_episodes=20",
          "train.eval_interval=0",
          "train.episodes=400"};
}

// The peer: a participant with no certificate, on the local profile of `domain`, with a reader
// and a writer on each training topic.
struct Intruder {
  explicit Intruder(int domain)
      : cfg(LoadConfig("", {"dds.domain=" + std::to_string(domain), "run.arenas=4"})),
        p(cfg.dds, "intruder"),
        status_w(p, dds::kStatusTopic, dds::Channel::kStatus),
        weights_w(p, dds::kWeightsTopic, dds::Channel::kWeights),
        episodes_w(p, dds::kEpisodesTopic, dds::Channel::kEvents, 64),
        transitions_w(p, dds::kTransitionsTopic, dds::Channel::kTransitions, 64),
        status_r(p, dds::kStatusTopic, dds::Channel::kStatus, 8),
        weights_r(p, dds::kWeightsTopic, dds::Channel::kWeights, 8),
        episodes_r(p, dds::kEpisodesTopic, dds::Channel::kEvents, 64),
        transitions_r(p, dds::kTransitionsTopic, dds::Channel::kTransitions, 64) {}

  // One round of look-alike samples as `run_id`'s learner `learner_id` and its actor 0.
  void Write(const std::string& run_id, uint64_t learner_id) {
    wire::LearnerStatus finished;
    finished.state(wire::LEARNER_FINISHED);
    finished.episodes(1000000);
    finished.run_id(run_id);
    finished.learner_id(learner_id);
    status_w.Write(finished);
    Rng rng(5);
    nn::Mlp net(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
    for (auto& layer : net.layers()) {
      layer.w = -layer.w;
      layer.b = -layer.b;
    }
    wire::Weights w;
    WeightsFromMlp(net, (WallMillis() + 300000) << 20, 1, &w);  // checksum recomputed
    w.run_id(run_id);
    w.learner_id(learner_id);
    weights_w.Write(w);
    wire::EpisodeStats e;
    e.run_id(run_id);
    e.actor_id(0);
    e.achieved(true);
    e.actor_instance(kMine);
    episodes_w.Write(e);
    wire::TransitionBatch b = testing::TwoTransitions(run_id, 0);
    b.batch_seq(++seq);
    transitions_w.Write(b);
    // Its own readers are matched too (one per topic): the run's would be the others.
    matched = std::max({matched, status_w.matched() - 1, weights_w.matched() - 1,
                        episodes_w.matched() - 1, transitions_w.matched() - 1});
  }
  // Samples of the run this peer managed to read. Its readers hear its own writers too, whose
  // samples it tells by their marks: a million episodes, a version from the future, its own
  // actor instance, two transitions (the run's batches are 48).
  void Read() {
    wire::LearnerStatus s;
    while (status_r.Take(&s)) read += s.episodes() != 1000000;
    wire::Weights w;
    while (weights_r.Take(&w)) read += (w.version() >> 20) < WallMillis();
    wire::EpisodeStats e;
    while (episodes_r.Take(&e)) read += e.actor_instance() != kMine;
    wire::TransitionBatch b;
    while (transitions_r.Take(&b)) read += b.count() != 2;
  }

  static constexpr uint64_t kMine = 0xBADBADBAD;

  DdqConfig cfg;
  dds::Participant p;
  dds::Writer<wire::LearnerStatus, wire::LearnerStatusPubSubType> status_w;
  dds::Writer<wire::Weights, wire::WeightsPubSubType> weights_w;
  dds::Writer<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes_w;
  dds::Writer<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions_w;
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status_r;
  dds::Reader<wire::Weights, wire::WeightsPubSubType> weights_r;
  dds::Reader<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes_r;
  dds::Reader<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions_r;
  uint64_t seq = 0;
  int matched = 0;    // the most readers any of its writers matched
  uint64_t read = 0;  // samples it read
};

TEST(SecureDefault, APeerWithoutACertificateCannotStopStarveOrSteerADefaultTrainRun) {
  const int domain = 181;
  const std::string d = testing::FreshDir("secure", "default");
  Intruder intruder(domain);
  // Before the learner starts: a finished status of another job, which a learner's probe for
  // another learner on the domain would take as the domain being in use.
  for (int k = 0; k < 10; ++k) {
    intruder.Write("another-job", 0x1234);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  Proc train(DefaultTrain(d + "/run", domain), d + "/t.out", d + "/t.err");
  std::string run_id;
  uint64_t learner_id = 0;
  int rounds = 0;
  // Bounded: at most 15000 rounds 20 ms apart, while the run lasts.
  for (; rounds < 15000 && train.running(); ++rounds) {
    if (run_id.empty()) {
      try {
        const auto run = nlohmann::json::parse(testing::ReadFile(d + "/run/run.json"));
        run_id = run["run_id"];
        learner_id = std::stoull(run["learner_id"].get<std::string>(), nullptr, 16);
      } catch (const std::exception&) {
      }
    }
    intruder.Write(run_id.empty() ? "another-job" : run_id, run_id.empty() ? 0x1234 : learner_id);
    intruder.Read();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(train.Wait(300 * kSlow)) << train.err();
  ASSERT_EQ(train.exit_code(), 0) << train.err();
  ASSERT_FALSE(run_id.empty()) << "the run never wrote run.json";
  RecordProperty("intruder_rounds", std::to_string(rounds));
  EXPECT_GT(rounds, 20) << "the run ended before the peer could try";
  const auto j = nlohmann::json::parse(train.out());
  EXPECT_EQ(j["dds_security"], Name(DdqConfig{}.dds.protection));
  EXPECT_EQ(j["episodes"], 400);
  EXPECT_EQ(j["state"], "finished");
  // Nothing of the peer's arrived anywhere, and it heard nothing of the run.
  EXPECT_EQ(intruder.matched, 0) << "a writer of the peer matched a reader of the run";
  EXPECT_EQ(intruder.read, 0u) << "the peer read samples of the run";
  for (const char* k : {"episodes_foreign", "batches_foreign", "batches_invalid"})
    EXPECT_EQ(j[k], 0) << k;
  for (int a = 0; a < 2; ++a) {
    const auto actor = nlohmann::json::parse(
        testing::ReadFile(d + "/run/logs/actor-" + std::to_string(a) + ".json"));
    EXPECT_EQ(actor["samples_foreign"], 0u) << a;
    EXPECT_EQ(actor["weights_rejected"], 0u) << a;
    EXPECT_TRUE(actor["learner_finished"].get<bool>()) << a;
    EXPECT_LT(actor["policy_version"].get<uint64_t>() >> 20, WallMillis()) << a;
  }

  // The same run undisturbed, on the same seed: its final evaluation is within noise. The
  // service is asynchronous (which actor's batch lands first varies), so two undisturbed runs
  // differ too; the bound is wide against that, narrow against a policy the peer had steered.
  Proc quiet(DefaultTrain(d + "/quiet", domain), d + "/q.out", d + "/q.err");
  ASSERT_TRUE(quiet.Wait(300 * kSlow)) << quiet.err();
  ASSERT_EQ(quiet.exit_code(), 0) << quiet.err();
  const auto q = nlohmann::json::parse(quiet.out());
  const double disturbed = j["eval"]["mean_reward"], undisturbed = q["eval"]["mean_reward"];
  RecordProperty("eval_mean_reward_disturbed", std::to_string(disturbed));
  RecordProperty("eval_mean_reward_undisturbed", std::to_string(undisturbed));
  EXPECT_NEAR(disturbed, undisturbed, 60.0);
  fs::remove_all(d);
}

// The robots' side as processes: `ddq pki init --ros2` makes a keystore, and `ddq twin` (the
// robots' enclave) and `ddq bridge` (the bridge's) join it through ROS 2's own switches, as a
// Pi's node would. A peer with no certificate writes 0.3 m/s to every robot for 5 s: no robot
// moves. Then the bridge drives a fresh twin: the robots move.
TEST(SecureDefault, ThroughAnSros2KeystoreOnlyTheBridgeMovesTheRobots) {
  const int domain = 183;
  const std::string d = testing::FreshDir("secure", "sros2");
  const std::string keystore = d + "/keystore";
  ASSERT_EQ(testing::Sh(DdqBinary() + " pki init --ros2 " + keystore + " --robots-domain " +
                        std::to_string(domain) + " > " + d + "/pki.out 2>&1"),
            0)
      << testing::ReadFile(d + "/pki.out");
  const std::string layouts = std::string(DDQ_SOURCE_DIR) + "/configs/layouts/paper.yaml";
  const std::string snapshot =
      std::string(DDQ_SOURCE_DIR) + "/docs/results/study60k_box/ddq_lr0.001_g0.85/final.ddq";
  ::setenv("ROS_DOMAIN_ID", std::to_string(domain).c_str(), 1);
  ::setenv("ROS_SECURITY_ENABLE", "true", 1);
  ::setenv("ROS_SECURITY_STRATEGY", "Enforce", 1);
  ::setenv("ROS_SECURITY_KEYSTORE", keystore.c_str(), 1);
  const std::string twin_seconds = std::to_string(int(10 * kSlow));
  Proc twin({DdqBinary(), "twin", "--layout", layouts, "--seconds", twin_seconds, "--json"},
            d + "/twin.out", d + "/twin.err");
  {
    DdsDef open;
    open.domain = domain;
    dds::Participant intruder(open, "intruder");
    using Twist = geometry_msgs::msg::Twist;
    using TwistType = geometry_msgs::msg::TwistPubSubType;
    std::vector<std::unique_ptr<dds::Writer<Twist, TwistType>>> cmd;
    for (int r = 0; r < 3; ++r)
      cmd.push_back(std::make_unique<dds::Writer<Twist, TwistType>>(
          intruder, "rt/robot" + std::to_string(r) + "/cmd_vel", dds::Channel::kRos2, 10));
    Twist go;
    go.linear().x(0.3);
    int matched = 0;
    for (int k = 0; k < 250 && twin.running(); ++k) {  // 5 s, 20 ms apart
      for (auto& w : cmd) {
        w->Write(go);
        matched = std::max(matched, w->matched());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(matched, 0) << "the peer without a certificate reached a robot";
  }
  ASSERT_TRUE(twin.Wait(60 * kSlow)) << twin.err();
  ASSERT_EQ(twin.exit_code(), 0) << twin.err();
  EXPECT_NE(
      twin.err().find("with DDS Security (the SROS2 enclave " + keystore + "/enclaves/ddq/robots)"),
      std::string::npos)
      << twin.err();
  const auto t = nlohmann::json::parse(twin.out());
  EXPECT_EQ(t["commands"], 0u);
  EXPECT_EQ(t["max_travel_m"], 0.0);

  // The control: the bridge's enclave drives a fresh twin.
  Proc twin2({DdqBinary(), "twin", "--layout", layouts, "--seconds", twin_seconds, "--json"},
             d + "/twin2.out", d + "/twin2.err");
  Proc bridge({DdqBinary(), "bridge", "--snapshot", snapshot, "--layout", layouts, "--json"},
              d + "/bridge.out", d + "/bridge.err");
  for (const char* v :
       {"ROS_DOMAIN_ID", "ROS_SECURITY_ENABLE", "ROS_SECURITY_STRATEGY", "ROS_SECURITY_KEYSTORE"})
    ::unsetenv(v);
  ASSERT_TRUE(twin2.Wait(60 * kSlow)) << twin2.err();
  bridge.Signal(SIGTERM);
  ASSERT_TRUE(bridge.Wait(30 * kSlow)) << bridge.err();
  EXPECT_EQ(bridge.exit_code(), 143) << bridge.err();
  EXPECT_EQ(bridge.err().find("runs without DDS Security"), std::string::npos) << bridge.err();
  const auto t2 = nlohmann::json::parse(twin2.out());
  EXPECT_GT(t2["commands"].get<uint64_t>(), 0u) << twin2.err();
  EXPECT_GT(t2["max_travel_m"].get<double>(), 0.1) << twin2.err();
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
