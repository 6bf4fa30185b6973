// DDS Security across hosts: four network namespaces on one bridged segment, a
// capture on the bridge, and the secure cluster profile (initial peers, no discovery server:
// Fast DDS 2.9.1 cannot combine the two).
//   host 0 (198.51.100.1): `ddq learner`, later `ddq bridge`;
//   host 1 (198.51.100.2): `ddq actor` and `ddq twin`;
//   host 2 (198.51.100.3): an intruder with no certificate;
//   host 3 (198.51.100.4): an intruder holding the actor's certificate and key.
// Both intruders (tests/dds_intruder.cc) write, for 15 s, weights at version 2^64 - 1 and
// finished statuses as the run's own learner, transition batches and episodes of the run, and
// cmd_vel to every robot. Nothing is accepted, and no robot moves. Then the bridge drives the
// twin across the link, which shows the robots' secure path works. No payload of the run's own
// processes crosses the segment in plaintext.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "netns_util.h"
#include "proc_util.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using testing::Cat;
using testing::DdqBinary;
using testing::InNetns;
using testing::Proc;

#if defined(DDQ_ASAN)
constexpr double kSlow = 5.0;  // sanitizer builds run several times slower
#else
constexpr double kSlow = 1.0;
#endif

constexpr int kTrainingDomain = 177, kRobotsDomain = 178;  // this file's own

// The secure cluster profile of host `k` with identity `role` ("" = none).
std::vector<std::string> Profile(int k, const std::string& pki, const std::string& role) {
  std::vector<std::string> s = {
      "dds.domain=" + std::to_string(kTrainingDomain),
      "dds.profile=cluster",
      "dds.shared_memory=false",
      "dds.interfaces=" + testing::Lan::Ip(k),
      "dds.initial_peers=" + testing::Lan::Ip(0) + "," + testing::Lan::Ip(1),
  };
  if (!role.empty()) s = Cat(s, {"dds.security_dir=" + pki, "dds.security_role=" + role});
  return s;
}

std::vector<std::string> Sets(const std::vector<std::string>& kv) {
  std::vector<std::string> out;
  for (const std::string& s : kv) out = Cat(out, {"--set", s});
  return out;
}

TEST(SecureNetns, IntrudersCannotTakeOverTheRunOrMoveARobotAndNothingCrossesInPlaintext) {
  const testing::Lan lan("S", 4);
  if (!lan.made) GTEST_SKIP() << lan.why;
  ASSERT_TRUE(lan.set_up);
  const std::string d = testing::FreshDir("secnetns", "run");
  const std::string pki = d + "/pki";
  ASSERT_EQ(testing::Sh(DdqBinary() + " pki init " + pki + " --training-domain " +
                        std::to_string(kTrainingDomain) + " --robots-domain " +
                        std::to_string(kRobotsDomain) + " > " + d + "/pki.log 2>&1"),
            0)
      << testing::ReadFile(d + "/pki.log");
  // The run's id is the marker looked for in the capture: every training sample carries it.
  const std::string run_id = "netns-secret-run-" + std::to_string(getpid());
  const std::vector<std::string> training = {
      "service.run_id=" + run_id,    "service.actors=1",          "run.arenas=4",
      "learner.learning_starts=200", "learner.planning_steps=1",  "train.eval_interval=0",
      "train.episodes=1000000",      "service.status_seconds=0.1"};
  const std::string layouts = std::string(DDQ_SOURCE_DIR) + "/configs/layouts/paper.yaml";
  const std::string snapshot =
      std::string(DDQ_SOURCE_DIR) + "/docs/results/study60k_box/ddq_lr0.001_g0.85/final.ddq";
  ::setenv("ROS_DOMAIN_ID", std::to_string(kRobotsDomain).c_str(), 1);

  testing::Capture capture(lan.hub);
  ASSERT_TRUE(capture.Start()) << capture.error();

  Proc learner(InNetns(lan.host(0), Cat({DdqBinary(), "learner", "--out", d + "/out", "--json"},
                                        Sets(Cat(Profile(0, pki, "learner"), training)))),
               d + "/learner.out", d + "/learner.err");
  nlohmann::json run;
  for (int k = 0; k < 300 * int(kSlow) && run.empty() && learner.running(); ++k) {
    try {
      run = nlohmann::json::parse(testing::ReadFile(d + "/out/run.json"));
    } catch (const std::exception&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  ASSERT_FALSE(run.empty()) << learner.err();
  const std::string learner_id = run["learner_id"];
  Proc actor(InNetns(lan.host(1), Cat({DdqBinary(), "actor", "--id", "0", "--json"},
                                      Sets(Cat(Profile(1, pki, "actor"), training)))),
             d + "/actor.out", d + "/actor.err");
  Proc twin(InNetns(lan.host(1), Cat({DdqBinary(), "twin", "--layout", layouts, "--json"},
                                     Sets(Profile(1, pki, "twin")))),
            d + "/twin.out", d + "/twin.err");

  // The intruders know the run id and the learner's id (as one that read them off a plaintext
  // run would), and the actor's id.
  const auto intruder = [&](int host, const std::string& label, const std::string& role,
                            const std::string& actor_id) {
    return InNetns(lan.host(host), Cat({std::string(DDQ_BINARY_DIR) + "/tests/dds_intruder",
                                        "--label", label, "--run-id", run_id, "--learner-id",
                                        learner_id, "--actor-id", actor_id, "--seconds", "15"},
                                       Sets(Profile(host, pki, role))));
  };
  // The one with a certificate takes an actor id over service.actors: the learner refuses it
  // (ActorRoster) if it hears it at all, and says so in its log.
  Proc nocert(intruder(2, "nocert-intruder", "", "0"), d + "/nocert.out", d + "/nocert.err");
  Proc stolen(intruder(3, "stolen-cert-intruder", "actor", "9"), d + "/stolen.out",
              d + "/stolen.err");
  ASSERT_TRUE(nocert.Wait(60 * kSlow)) << nocert.err();
  ASSERT_TRUE(stolen.Wait(60 * kSlow)) << stolen.err();
  ASSERT_EQ(nocert.exit_code(), 0) << nocert.err();
  ASSERT_EQ(stolen.exit_code(), 0) << stolen.err();
  ASSERT_TRUE(learner.running()) << "the learner ended during the intrusion\n" << learner.err();
  ASSERT_TRUE(actor.running()) << "the actor ended during the intrusion\n" << actor.err();
  for (Proc* p : {&twin, &actor, &learner}) {
    p->Signal(SIGTERM);
    ASSERT_TRUE(p->Wait(30 * kSlow)) << p->err();
    EXPECT_EQ(p->exit_code(), 143) << p->err();
  }

  // Phase 2, the control: the bridge on host 0 drives a fresh twin on host 1.
  Proc twin2(InNetns(lan.host(1), Cat({DdqBinary(), "twin", "--layout", layouts, "--seconds",
                                       std::to_string(kSlow > 1 ? 30 : 12), "--json"},
                                      Sets(Profile(1, pki, "twin")))),
             d + "/twin2.out", d + "/twin2.err");
  Proc bridge(InNetns(lan.host(0), Cat({DdqBinary(), "bridge", "--snapshot", snapshot, "--layout",
                                        layouts, "--json"},
                                       Sets(Profile(0, pki, "bridge")))),
              d + "/bridge.out", d + "/bridge.err");
  ASSERT_TRUE(twin2.Wait(60 * kSlow)) << twin2.err();
  bridge.Signal(SIGTERM);
  ASSERT_TRUE(bridge.Wait(30 * kSlow)) << bridge.err();
  capture.Stop();
  ::unsetenv("ROS_DOMAIN_ID");

  // What the intruders could do: the one without a certificate writes, but no one ever
  // matches it; the actor's certificate may write experience only, and not on the robots'
  // domain at all.
  auto n = nlohmann::json::parse(nocert.out());
  for (const char* t : {"ddq/learner_status", "ddq/weights", "ddq/transitions", "ddq/episodes",
                        "rt/robot0/cmd_vel"}) {
    EXPECT_FALSE(n[t]["refused"].get<bool>()) << t;
    EXPECT_GT(n[t]["written"].get<uint64_t>(), 0u) << t;
    EXPECT_EQ(n[t]["matched_max"], 0) << t << " of the intruder without a certificate matched";
  }
  auto s = nlohmann::json::parse(stolen.out());
  EXPECT_TRUE(s["ddq/learner_status"]["refused"].get<bool>()) << s.dump();
  EXPECT_TRUE(s["ddq/weights"]["refused"].get<bool>()) << s.dump();
  EXPECT_TRUE(s["robots_domain_refused"].get<bool>() ||
              s["rt/robot0/cmd_vel"]["refused"].get<bool>())
      << s.dump();
  EXPECT_GT(s["ddq/transitions"]["matched_max"].get<int>(), 0) << s.dump();

  // The learner trained on its actor across the link, and used nothing of the intruders'.
  const auto l = nlohmann::json::parse(learner.out());
  const auto a = nlohmann::json::parse(actor.out());
  const auto t1 = nlohmann::json::parse(twin.out());
  const auto t2 = nlohmann::json::parse(twin2.out());
  // The figures of docs/SECURITY.md, all from one run.
  for (const auto& [name, value] :
       {std::pair<std::string, nlohmann::json>{"nocert_status_written",
                                               n["ddq/learner_status"]["written"]},
        {"stolen_transitions_written", s["ddq/transitions"]["written"]},
        {"learner_episodes", l["episodes"]},
        {"learner_transitions_inserted", l["transitions_inserted"]},
        {"learner_batches_foreign", l["batches_foreign"]},
        {"learner_episodes_foreign", l["episodes_foreign"]},
        {"actor_weights_received", a["weights_received"]},
        {"twin_commands_during_intrusion", t1["commands"]},
        {"twin_travel_during_intrusion_m", t1["max_travel_m"]},
        {"control_commands", t2["commands"]},
        {"control_travel_m", t2["max_travel_m"]}})
    RecordProperty(name, value.dump());
  EXPECT_EQ(l["run_id"], run_id);
  EXPECT_GT(l["episodes"].get<uint64_t>(), 0u) << learner.err();
  EXPECT_GT(l["transitions_inserted"].get<uint64_t>(), 0u);
  EXPECT_EQ(l["actors_duplicate"], 0) << "a second 'actor 0' was heard";
  EXPECT_EQ(l["actors_seen"], 1);
  EXPECT_GT(l["batches_foreign"].get<uint64_t>(), 0u) << "the stolen certificate's batches";
  EXPECT_NE(learner.err().find("from actor 9"), std::string::npos) << learner.err();
  // The actor followed the real learner only: no weight or status of an intruder reached it.
  EXPECT_FALSE(a["learner_finished"].get<bool>()) << "a finished status reached the actor";
  EXPECT_GT(a["weights_received"].get<uint64_t>(), 0u) << actor.err();
  EXPECT_EQ(a["weights_rejected"], 0);
  EXPECT_EQ(a["samples_foreign"], 0);
  EXPECT_GT(a["policy_version"].get<uint64_t>(), 0u);
  EXPECT_LT(a["policy_version"].get<uint64_t>() >> 20, uint64_t(1) << 44);  // a wall-clock stamp
  // No robot moved, and no cmd_vel at all reached the twin.
  EXPECT_EQ(t1["commands"], 0) << twin.err();
  EXPECT_LT(t1["max_travel_m"].get<double>(), 1e-6);
  // The control: the bridge's commands crossed and moved the robots.
  EXPECT_GT(t2["commands"].get<uint64_t>(), 0u) << twin2.err() << bridge.err();
  EXPECT_GT(t2["max_travel_m"].get<double>(), 0.05);

  // The capture: plenty of the run's own traffic crossed, and none of it in plaintext. The
  // run id is in every training sample; the type names are in the endpoint discovery that
  // discovery protection encrypts. (The certificates and the permissions document, topic
  // names included, are public and cross in the clear in the authentication handshake.)
  const auto& src = capture.sources();
  RecordProperty("capture_frames_dropped", std::to_string(capture.dropped()));
  for (int k : {0, 1}) {
    const std::string ip = testing::Lan::Ip(k);
    ASSERT_TRUE(src.count(ip)) << "nothing from " << ip << " crossed the segment";
    RecordProperty("bytes_from_" + ip, std::to_string(src.at(ip).bytes));
    EXPECT_GT(src.at(ip).bytes, 100000u) << ip;
    for (const std::string& marker : {run_id, std::string("ddq::wire::"),
                                      std::string("geometry_msgs::msg::"), std::string("ddq_msgs")})
      EXPECT_FALSE(capture.Contains(ip, marker)) << marker << " crossed in plaintext from " << ip;
  }
  // The control: the capture does see plaintext, e.g. the participant name in the discovery
  // announcements of the intruder that has no security at all.
  EXPECT_TRUE(capture.Contains(testing::Lan::Ip(2), "nocert-intruder"));
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
