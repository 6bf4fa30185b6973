// Fault tolerance with real processes (issue: "Faults"): bin/ddq learner and actors started,
// killed with -9 and restarted; a corrupted checkpoint; two hosts in network namespaces. Each
// test uses a DDS domain of its own (130-135 and 140; train_test.cc has 136-139), so parallel
// ctest runs never meet.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <tuple>

#include "checkpoint.pb.h"
#include "core/config/run_config.h"
#include "core/dds/dds.h"
#include "core/dds/pinning.h"
#include "core/dds/roles_dds.h"
#include "core/dds/wire_check.h"
#include "core/io/snapshot_io.h"
#include "core/policy/q_policy.h"
#include "netns_util.h"
#include "proc_util.h"
#include "trainingPubSubTypes.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using testing::Cat;
using testing::DdqBinary;
using testing::Proc;
using Clock = std::chrono::steady_clock;

#if defined(DDQ_ASAN)
constexpr double kSlow = 5.0;  // sanitizer builds run several times slower
#else
constexpr double kSlow = 1.0;
#endif

std::string TempDir(const std::string& name) { return testing::FreshDir("fault", name); }

std::vector<std::string> Common(int domain) {
  // These tests are about faults, not attackers (tests/secure_default_test.cc is): the
  // processes run without DDS Security, and the tests' own readers can watch them.
  return {"--set",
          "dds.domain=" + std::to_string(domain),
          "dds.allow_insecure=true",
          "run.arenas=4",
          "learner.learning_starts=500",
          "learner.planning_steps=1",
          "train.eval_interval=0",
          "train.eval_episodes=10",
          "service.status_seconds=0.1"};
}

// Watches ddq/learner_status from the test process.
class StatusWatcher {
 public:
  explicit StatusWatcher(int domain)
      : cfg_(LoadConfig("", {"dds.domain=" + std::to_string(domain)})),
        p_(cfg_.dds, "test-watcher"),
        r_(p_, dds::kStatusTopic, dds::Channel::kStatus),
        e_(p_, dds::kEpisodesTopic, dds::Channel::kEvents, 4096) {}
  const wire::LearnerStatus& Latest() {
    wire::LearnerStatus s;
    while (r_.Take(&s))
      if (CheckLearnerStatus(s).empty()) last_ = s;
    wire::EpisodeStats e;
    while (e_.Take(&e)) episodes_.push_back(e);
    return last_;
  }
  std::vector<wire::EpisodeStats>& episodes() { return episodes_; }
  template <class Pred>
  bool WaitFor(Pred pred, double seconds) {
    const auto t0 = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - t0).count() < seconds * kSlow) {
      if (pred(Latest())) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return pred(Latest());
  }

 private:
  DdqConfig cfg_;
  dds::Participant p_;
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> r_;
  dds::Reader<wire::EpisodeStats, wire::EpisodeStatsPubSubType> e_;
  wire::LearnerStatus last_;
  std::vector<wire::EpisodeStats> episodes_;
};

double FirstWeightsMillis(const std::string& log) {
  std::smatch m;
  static const std::regex re("first weights \\(version [0-9]+\\) after ([0-9]+) ms");
  return std::regex_search(log, m, re) ? std::stod(m[1]) : -1;
}

// A process killed with -9 leaves its shared-memory transport segments in /dev/shm; enough of
// them (hundreds, after many local runs) made a later participant abort on a dead owner's
// mutex. Fast DDS's own tool removes the segments no live process holds, before and after
// these tests.
class ShmZombieCleaner : public ::testing::Environment {
 public:
  void SetUp() override { Clean(); }
  void TearDown() override { Clean(); }

 private:
  static void Clean() {
    testing::Sh("command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1");
  }
};
const auto* const kShmCleaner = ::testing::AddGlobalTestEnvironment(new ShmZombieCleaner);

// Not run by itself (DISABLED_): tests/leftovers_test.sh runs it and kills it with -9 midway, to
// show that tests/sweep.sh removes what a killed test leaves. It makes one of each: a temp
// folder, two network namespaces with an /etc/netns hosts file (where it can), and a DDS
// participant's shared-memory segments; lists them in $DDQ_LEFTOVERS_MARKER; and waits (at most
// 120 s) to be killed.
TEST(Leftovers, DISABLED_MakeOneOfEachAndWaitToBeKilled) {
  const char* marker = std::getenv("DDQ_LEFTOVERS_MARKER");
  ASSERT_NE(marker, nullptr) << "run by tests/leftovers_test.sh";
  const std::string d = TempDir("leftover");
  std::ofstream(d + "/file") << "x";
  const testing::VethPair net("LM");
  if (net.made) testing::VethPair::WriteHosts(net.b, "127.0.0.1 localhost\n");
  StatusWatcher w(139);
  std::string list = "dir " + d + "\n";
  if (net.made) list += "netns " + net.a + "\nnetns " + net.b + "\netc /etc/netns/" + net.b + "\n";
  std::ofstream(std::string(marker) + ".part") << list;
  fs::rename(std::string(marker) + ".part", marker);
  for (int i = 0; i < 1200; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  FAIL() << "was not killed within 120 s";
}

TEST(Fault, KilledActorLeavesLearnerTrainingAndARestartRejoins) {
  const int domain = 130;
  const std::string d = TempDir("actor");
  const auto sets = Common(domain);
  StatusWatcher w(domain);
  Proc learner(
      Cat({DdqBinary(), "learner", "--out", d + "/out"}, Cat(sets, {"train.episodes=100000000"})),
      d + "/learner.out", d + "/learner.err");
  Proc a0(Cat({DdqBinary(), "actor", "--id", "0", "--actors", "2"}, sets), d + "/a0.out",
          d + "/a0.err");
  auto a1 = std::make_unique<Proc>(Cat({DdqBinary(), "actor", "--id", "1", "--actors", "2"}, sets),
                                   d + "/a1.out", d + "/a1.err");
  ASSERT_TRUE(
      w.WaitFor([](const auto& s) { return s.q_updates() > 200 && s.actors_seen() == 2; }, 60))
      << learner.err();
  a1->Signal(SIGKILL);
  ASSERT_TRUE(a1->Wait(5));
  const uint64_t after_kill = w.Latest().q_updates();
  EXPECT_TRUE(w.WaitFor([&](const auto& s) { return s.q_updates() > after_kill + 100; }, 30))
      << "the learner stopped training when an actor died";
  EXPECT_TRUE(learner.running());
  EXPECT_TRUE(a0.running());

  // The restarted actor gets the current weights (not an older version: the weights topic
  // keeps the newest for a late joiner) and plays again. How long that took is a figure for
  // the record, not an assertion (a loaded machine is slow).
  w.episodes().clear();
  const uint64_t published = w.Latest().policy_version();
  ASSERT_GT(published, 0u);
  a1 = std::make_unique<Proc>(Cat({DdqBinary(), "actor", "--id", "1", "--actors", "2"}, sets),
                              d + "/a1b.out", d + "/a1b.err");
  uint64_t first_version = 0;
  const bool rejoined = w.WaitFor(
      [&](const auto&) {
        for (const auto& e : w.episodes())
          if (e.actor_id() == 1) {
            first_version = e.policy_version();
            return true;
          }
        return false;
      },
      60);
  EXPECT_TRUE(rejoined) << a1->err();
  EXPECT_GE(first_version, published) << "the restarted actor played with older weights";
  const double ms = FirstWeightsMillis(a1->err());
  ASSERT_GE(ms, 0) << a1->err();
  RecordProperty("restarted_actor_first_weights_ms", std::to_string(ms));

  for (Proc* p : {&learner, &a0, a1.get()}) p->Signal(SIGTERM);
  for (Proc* p : {&learner, &a0, a1.get()}) {
    ASSERT_TRUE(p->Wait(60));
    EXPECT_EQ(p->exit_code(), 143) << p->err();  // stopped by SIGTERM, cleanly
  }
  fs::remove_all(d);
}

TEST(Fault, KilledLearnerLeavesActorsRunningAndResumes) {
  const int domain = 131;
  const std::string d = TempDir("learner");
  const auto sets =
      Cat(Common(domain), {"train.episodes=100000000", "service.checkpoint_seconds=1"});
  StatusWatcher w(domain);
  auto learner = std::make_unique<Proc>(Cat({DdqBinary(), "learner", "--out", d + "/out"}, sets),
                                        d + "/learner.out", d + "/learner.err");
  Proc actor(Cat({DdqBinary(), "actor", "--id", "0", "--actors", "1"}, sets), d + "/a0.out",
             d + "/a0.err");
  ASSERT_TRUE(w.WaitFor([](const auto& s) { return s.q_updates() > 300; }, 60)) << learner->err();
  // Let at least one periodic checkpoint land, then kill the learner between two of them.
  const std::string ckpt = d + "/out/checkpoints";
  ASSERT_TRUE(w.WaitFor([&](const auto&) { return fs::exists(ckpt) && !fs::is_empty(ckpt); }, 30));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  learner->Signal(SIGKILL);
  ASSERT_TRUE(learner->Wait(5));
  const auto killed_at = Clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const wire::LearnerStatus before = w.Latest();  // the last status it got out
  // What a resume must start from: the newest checkpoint on disk at the kill.
  const auto on_disk = LoadLatestGoodCheckpoint(ckpt, "checkpoint");
  ASSERT_TRUE(on_disk.has_value());
  pb::Checkpoint saved;
  ASSERT_TRUE(saved.ParseFromString(on_disk->payload));

  // The actor keeps running without a learner.
  std::this_thread::sleep_for(std::chrono::seconds(3));
  ASSERT_TRUE(actor.running()) << actor.err();

  learner =
      std::make_unique<Proc>(Cat({DdqBinary(), "learner", "--out", d + "/out", "--resume"}, sets),
                             d + "/learner2.out", d + "/learner2.err");
  // Resumed from its checkpoint: it reports the restored counts, then trains on past them with
  // the same actor process, which reconnected on its own.
  ASSERT_TRUE(w.WaitFor(
      [&](const auto& s) {
        return s.wall_seconds() > 0 && s.q_updates() > before.q_updates() + 100;
      },
      60))
      << learner->err();
  const std::string log = learner->err();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex("at episode ([0-9]+), ([0-9]+) Q updates")))
      << log;
  const uint64_t restored_updates = std::stoull(m[2]);
  EXPECT_GT(restored_updates, 0u);
  EXPECT_EQ(restored_updates, saved.q_updates());
  // The last status may be up to one status period older than the checkpoint.
  const uint64_t lost =
      before.q_updates() > restored_updates ? before.q_updates() - restored_updates : 0;
  RecordProperty("q_updates_lost", std::to_string(lost));
  RecordProperty("q_updates_lost_fraction",
                 std::to_string(double(lost) / double(before.q_updates())));
  std::cout << "learner kill -9: " << lost << " of " << before.q_updates()
            << " Q updates lost (checkpoint every 1 s); back to the pre-kill count "
            << std::chrono::duration<double>(Clock::now() - killed_at).count()
            << " s after the kill\n";
  EXPECT_TRUE(actor.running());
  EXPECT_NE(actor.err().find("first weights"), std::string::npos);

  learner->Signal(SIGTERM);
  actor.Signal(SIGTERM);
  ASSERT_TRUE(learner->Wait(60));
  ASSERT_TRUE(actor.Wait(60));
  EXPECT_EQ(learner->exit_code(), 143) << learner->err();
  EXPECT_EQ(actor.exit_code(), 143) << actor.err();
  fs::remove_all(d);
}

TEST(Fault, CorruptLatestCheckpointFallsBackToThePreviousOne) {
  const int domain = 132;
  const std::string d = TempDir("corrupt");
  const auto sets =
      Cat(Common(domain), {"train.episodes=100000000", "service.checkpoint_seconds=0.5"});
  StatusWatcher w(domain);
  {
    Proc learner(Cat({DdqBinary(), "learner", "--out", d + "/out"}, sets), d + "/l.out",
                 d + "/l.err");
    Proc actor(Cat({DdqBinary(), "actor"}, sets), d + "/a.out", d + "/a.err");
    ASSERT_TRUE(w.WaitFor([&](const auto& s) { return s.episodes() > 40; }, 60)) << learner.err();
    // Two periodic checkpoints on disk, however slowly a loaded machine writes them.
    const std::string ckpt = d + "/out/checkpoints";
    const auto count = [&] {
      int n = 0;
      if (fs::exists(ckpt))
        for (const auto& e : fs::directory_iterator(ckpt)) n += e.path().extension() == ".ddq";
      return n;  // a checkpoint being written is a .tmp file beside them
    };
    ASSERT_TRUE(w.WaitFor([&](const auto&) { return count() >= 2; }, 60)) << learner.err();
    learner.Signal(SIGTERM);
    actor.Signal(SIGTERM);
    ASSERT_TRUE(learner.Wait(60));
    ASSERT_TRUE(actor.Wait(60));
    ASSERT_EQ(learner.exit_code(), 143) << learner.err();
  }
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(d + "/out/checkpoints"))
    files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 2u);
  const std::string newest = files.back(), previous = files[files.size() - 2];
  {
    std::fstream f(newest, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(std::streamoff(fs::file_size(newest) / 2));
    f.write("garbage!", 8);
  }
  Proc resumed(Cat({DdqBinary(), "learner", "--out", d + "/out", "--resume", "--json"},
                   Cat(sets, {"service.idle_exit_seconds=1"})),
               d + "/r.out", d + "/r.err");
  ASSERT_TRUE(resumed.Wait(60 * kSlow));
  EXPECT_EQ(resumed.exit_code(), 0) << resumed.err();
  const std::string log = resumed.err();
  EXPECT_NE(log.find("skipped bad checkpoint " + newest), std::string::npos) << log;
  EXPECT_NE(log.find("resumed from " + previous), std::string::npos) << log;
  fs::remove_all(d);
}

using testing::VethPair;

// Two hosts: the learner and the discovery server in one network namespace, an actor in
// another, joined by a veth pair. The actor names both hosts by name, as a cluster's configs do:
// `ip netns exec` reads its /etc/hosts from /etc/netns/<namespace>/hosts.
TEST(Fault, TwoHostsThroughADiscoveryServer) {
  const int domain = 133;
  if (testing::Sh("command -v fast-discovery-server >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "fast-discovery-server is not on PATH (fastdds-tools; scripts/setup installs "
                    "it)";
  const VethPair net("AB");
  if (!net.made) GTEST_SKIP() << net.why;
  ASSERT_TRUE(net.set_up);
  const std::string &a = net.a, &b = net.b;
  const std::string d = TempDir("hosts");
  const std::vector<std::string> cluster = {"dds.profile=cluster",
                                            "dds.discovery_server=198.51.100.1:11811",
                                            "dds.shared_memory=false", "train.episodes=60"};
  const auto in = testing::InNetns;
  // The server binary itself, not the `fastdds discovery` wrapper: the wrapper would leave its
  // child running when it is signalled (ip netns exec execs, so the pid is the server's).
  Proc server(in(a, {"fast-discovery-server", "-i", "0", "-l", "198.51.100.1", "-p", "11811"}),
              d + "/s.out", d + "/s.err");
  Proc learner(in(a, Cat({DdqBinary(), "learner", "--out", d + "/out", "--json"},
                         Cat(Common(domain), Cat(cluster, {"dds.interfaces=198.51.100.1"})))),
               d + "/l.out", d + "/l.err");
  VethPair::WriteHosts(b,
                       "127.0.0.1 localhost\n198.51.100.1 ddq-learner-host\n"
                       "198.51.100.2 ddq-actor-host\n");
  std::vector<std::string> by_name = {
      "dds.profile=cluster", "dds.discovery_server=ddq-learner-host:11811",
      "dds.interfaces=ddq-actor-host", "dds.shared_memory=false", "train.episodes=60"};
  Proc actor(in(b, Cat({DdqBinary(), "actor", "--json"}, Cat(Common(domain), by_name))),
             d + "/a.out", d + "/a.err");
  // The learner ends when the actor's 60 episodes have crossed the link.
  ASSERT_TRUE(learner.Wait(120 * kSlow))
      << "no training across the link\nlearner: " << learner.err() << "\nactor: " << actor.err()
      << "\nserver: " << server.out();
  EXPECT_EQ(learner.exit_code(), 0) << learner.err();
  const auto j = nlohmann::json::parse(learner.out());
  EXPECT_EQ(j["episodes"], 60);
  EXPECT_EQ(j["actors_seen"], 1);
  EXPECT_GT(j["transitions_inserted"].get<uint64_t>(), 0u);
  EXPECT_GT(j["q_updates"].get<uint64_t>(), 0u);
  ASSERT_TRUE(actor.Wait(30 * kSlow)) << actor.err();
  EXPECT_EQ(actor.exit_code(), 0) << actor.err();
  const auto ja = nlohmann::json::parse(actor.out());
  EXPECT_TRUE(ja["learner_finished"].get<bool>());
  EXPECT_GT(ja["weights_received"].get<uint64_t>(), 1u);
  server.Signal(SIGTERM);
  EXPECT_TRUE(server.Wait(10)) << "the discovery server did not stop";
  fs::remove_all(d);
}

// The local profile's isolation: a whole `ddq train`, model server included, inside
// a network namespace that has a veth with an address on it. Not one packet leaves by the veth:
// the local profile keeps DDS on shared memory and 127.0.0.1, and the server binds loopback.
// IPv6 is off on the veth, so the kernel's own neighbour discovery adds nothing to the count.
TEST(Fault, TheLocalProfileSendsNothingOnTheNetwork) {
  const int domain = 134;
  const VethPair net("IJ");
  if (!net.made) GTEST_SKIP() << net.why;
  ASSERT_TRUE(net.set_up);
  const std::string &a = net.a, &b = net.b, &va = net.va, &vb = net.vb;
  const auto packets = VethPair::Packets;
  const uint64_t tx0 = packets(a, va, "tx"), rx0 = packets(b, vb, "rx");
  const std::string d = TempDir("isolation");
  std::vector<std::string> cmd = {"ip",    "netns",    "exec",     a,   DdqBinary(), "train",
                                  "--out", d + "/run", "--actors", "1", "--json"};
  cmd = Cat(cmd, Cat(Common(domain), {"train.episodes=60"}));
  Proc train(cmd, d + "/t.out", d + "/t.err");
  ASSERT_TRUE(train.Wait(300 * kSlow)) << train.err();
  ASSERT_EQ(train.exit_code(), 0) << train.err();
  EXPECT_EQ(nlohmann::json::parse(train.out())["episodes"], 60);
  const uint64_t tx = packets(a, va, "tx") - tx0, rx = packets(b, vb, "rx") - rx0;
  RecordProperty("veth_tx_packets", std::to_string(tx));
  EXPECT_EQ(tx, 0u) << "packets left the namespace by its veth during a local-profile run";
  EXPECT_EQ(rx, 0u) << "the veth's peer received packets";
  // The control: the counter does see traffic that goes out by the veth.
  const uint64_t before = packets(a, va, "tx");
  testing::Sh("ip netns exec " + a + " bash -c 'echo x > /dev/udp/198.51.100.2/9' 2>/dev/null");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_GE(packets(a, va, "tx") - before, 1u) << "the packet counter sees nothing at all";
  fs::remove_all(d);
}

// The pid of a child of `parent` whose command line holds `word` (-1 when none).
pid_t ChildWith(pid_t parent, const std::string& word) {
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string stat = testing::ReadFile(e.path().string() + "/stat");
    const size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 2));
    char state;
    pid_t ppid = 0;
    rest >> state >> ppid;
    std::string cmdline = testing::ReadFile(e.path().string() + "/cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (ppid == parent && cmdline.find(word) != std::string::npos) return pid_t(std::stoi(name));
  }
  return -1;
}

// <out>/run.json of a `ddq train` as it starts (empty when it is not there in time).
nlohmann::json WaitForRunFile(const std::string& out, Proc& train) {
  for (int k = 0; k < 600 * int(kSlow) && train.running(); ++k) {
    try {
      return nlohmann::json::parse(testing::ReadFile(out + "/run.json"));
    } catch (const std::exception&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  return {};
}

// Pinned sources, the defence under DDS Security: during a `ddq train` with security turned off
// (dds.allow_insecure; tests/secure_default_test.cc is the default, secured run), a peer on
// the domain writes what used to stop or freeze a run: finished statuses, weights at version
// 2^64 - 1, weights from a "newer" learner, and episodes that would fill the budget. The run
// reaches its budget on its own actor's episodes, and both sides count what they ignored.
TEST(Fault, AForeignParticipantCannotStopOrFreezeATrainRun) {
  const int domain = 135;
  const std::string d = TempDir("foreign");
  Proc train(Cat({DdqBinary(), "train", "--out", d + "/run", "--actors", "1", "--json"},
                 Cat(Common(domain), {"train.episodes=400"})),
             d + "/t.out", d + "/t.err");
  const nlohmann::json run = WaitForRunFile(d + "/run", train);
  ASSERT_FALSE(run.empty()) << train.err();
  const std::string run_id = run["run_id"];
  const uint64_t learner_id = std::stoull(run["learner_id"].get<std::string>(), nullptr, 16);

  const DdqConfig cfg = LoadConfig("", {"dds.domain=" + std::to_string(domain), "run.arenas=4"});
  dds::Participant intruder(cfg.dds, "intruder");
  dds::Writer<wire::LearnerStatus, wire::LearnerStatusPubSubType> sw(intruder, dds::kStatusTopic,
                                                                     dds::Channel::kStatus);
  dds::Writer<wire::Weights, wire::WeightsPubSubType> ww(intruder, dds::kWeightsTopic,
                                                         dds::Channel::kWeights);
  dds::Writer<wire::EpisodeStats, wire::EpisodeStatsPubSubType> ew(intruder, dds::kEpisodesTopic,
                                                                   dds::Channel::kEvents, 64);
  Rng rng(5);
  const nn::Mlp net(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  int rounds = 0;
  int matched = 0;  // the run's readers of episodes the intruder reached
  // Bounded: at most 3000 rounds of 7 samples, 20 ms apart, while the run lasts.
  for (; rounds < 3000 && train.running(); ++rounds) {
    wire::LearnerStatus finished;
    finished.state(wire::LEARNER_FINISHED);
    finished.episodes(1000000);
    for (const auto& [r, l] : {std::pair<std::string, uint64_t>{"intruders-run", learner_id},
                               {run_id, learner_id + 1}}) {
      finished.run_id(r);
      finished.learner_id(l);
      sw.Write(finished);
    }
    wire::Weights w;
    WeightsFromMlp(net, std::numeric_limits<uint64_t>::max(), 1, &w);  // checksum matches
    w.run_id(run_id);
    w.learner_id(learner_id);
    ww.Write(w);
    w.run_id("intruders-run");
    ww.Write(w);
    WeightsFromMlp(net, (WallMillis() + 1000) << 20, 1, &w);  // "newer", from another learner
    w.run_id(run_id);
    w.learner_id(learner_id + 1);
    ww.Write(w);
    wire::EpisodeStats e;
    e.achieved(true);
    for (const auto& [r, id] :
         {std::pair<std::string, uint32_t>{"intruders-run", 0}, {run_id, 7}}) {
      e.run_id(r);
      e.actor_id(id);
      ew.Write(e);
    }
    matched = std::max(matched, ew.matched());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(train.Wait(300 * kSlow)) << train.err();
  ASSERT_EQ(train.exit_code(), 0) << train.err();
  RecordProperty("intruder_rounds", std::to_string(rounds));
  ASSERT_GT(matched, 0) << "the intruder never reached the run's episode readers in " << rounds
                        << " rounds";
  const auto j = nlohmann::json::parse(train.out());
  EXPECT_EQ(j["episodes"], 400);
  EXPECT_EQ(j["run_id"], run_id);
  EXPECT_EQ(j["state"], "finished");
  EXPECT_GT(j["episodes_foreign"].get<uint64_t>(), 0u);
  const auto actor = nlohmann::json::parse(testing::ReadFile(d + "/run/logs/actor-0.json"));
  EXPECT_TRUE(actor["learner_finished"].get<bool>());
  EXPECT_GT(actor["samples_foreign"].get<uint64_t>(), 0u);
  EXPECT_GT(actor["weights_rejected"].get<uint64_t>(), 0u);
  EXPECT_LT(actor["policy_version"].get<uint64_t>() >> 20, WallMillis());
  fs::remove_all(d);
}

// A run that stops making progress ends with an error that says so: its only
// actor is frozen with SIGSTOP, and `train` stops the run after service.stall_seconds instead
// of printing the same progress line for ever. The frozen actor is stopped too.
TEST(Fault, TrainEndsARunThatMakesNoProgress) {
  const int domain = 140;
  const std::string d = TempDir("stall");
  Proc train(Cat({DdqBinary(), "train", "--out", d + "/run", "--actors", "1", "--json"},
                 Cat(Common(domain), {"train.episodes=100000000", "service.stall_seconds=5"})),
             d + "/t.out", d + "/t.err");
  ASSERT_FALSE(WaitForRunFile(d + "/run", train).empty()) << train.err();
  StatusWatcher w(domain);
  ASSERT_TRUE(w.WaitFor([](const auto& s) { return s.q_updates() > 0; }, 120)) << train.err();
  pid_t actor = -1;
  for (int k = 0; k < 100 && actor < 0; ++k) {
    actor = ChildWith(train.pid(), " actor ");
    if (actor < 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_GT(actor, 0);
  ASSERT_EQ(kill(actor, SIGSTOP), 0);
  ASSERT_TRUE(train.Wait(120 * kSlow)) << train.err();
  EXPECT_EQ(train.exit_code(), 1) << train.err();
  EXPECT_NE(train.err().find("no progress for 5 s (service.stall_seconds)"), std::string::npos)
      << train.err();
  EXPECT_NE(kill(actor, 0), 0) << "the frozen actor was left behind";
  EXPECT_FALSE(ListCheckpoints(d + "/run/checkpoints").empty()) << "no final checkpoint";
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
