// `ddq train` supervises its children (docs/SERVICE.md, "Supervision"): a child that keeps
// dying ends the run, naming it and its log. The soak, where killed children are restarted and
// the run ends as an undisturbed one does, is tests/soak_test.cc. Domains 186 and 187 belong to
// this file.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/train_children.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using testing::Proc;
using testing::ReadFile;
using namespace testing;  // the run's children (tests/train_children.h)

// A child that keeps dying ends the run: more than service.restart_limit deaths within the
// window stop it with exit code 1, naming the child, the limit and its log's last lines.
TEST(Supervision, ACrashLoopEndsTheRunNamingTheChildAndItsLastLogLines) {
  const std::string d = testing::FreshDir("supervision", "loop");
  const std::string out = d + "/run";
  Proc train(Train(out, 186, 100000000,
                   {"service.actors=2", "service.restart_limit=2", "run.arenas=4",
                    "service.restart_window_seconds=600"}),
             d + "/t.out", d + "/t.err");
  ASSERT_TRUE(AllChildrenUp(out, train, 120)) << train.err();
  const std::string actor1 = ChildPatterns(out).at("actor 1");
  std::set<pid_t> seen;
  pid_t last = -1;
  for (int kill = 0; kill < 3 && train.running(); ++kill) {
    std::vector<pid_t> pids;
    for (int t = 0; t < 200 && train.running(); ++t) {
      pids = Pgrep(actor1);
      if (pids.size() == 1 && !seen.count(pids[0])) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(pids.size(), 1u) << "kill " << kill << "\n" << train.err();
    seen.insert(pids[0]);
    last = pids[0];
    // Killed once it has logged: its log's last lines are in the message.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    ASSERT_EQ(::kill(pids[0], SIGKILL), 0);
  }
  ASSERT_TRUE(train.Wait(120)) << train.err();
  EXPECT_EQ(train.exit_code(), 1) << train.err();
  const std::string err = train.err();
  EXPECT_NE(err.find("actor 1 (pid " + std::to_string(last)), std::string::npos) << err;
  EXPECT_NE(err.find("3 deaths within 600 s, over service.restart_limit (2)"), std::string::npos)
      << err;
  EXPECT_NE(err.find("the last lines of " + out + "/logs/actor-1.log.2"), std::string::npos) << err;
  EXPECT_NE(err.find("\n    ["), std::string::npos) << "no log line quoted\n" << err;
  const nlohmann::json j = Summary(train);
  EXPECT_EQ(j["restarts"].value("actor 1", -1), 2) << j.dump();
  EXPECT_EQ(j["restarts"].value("actor 0", -1), 0) << j.dump();
  fs::remove_all(d);
}

// The run folder's disk fails for a while (here: its checkpoints and snapshots folders are
// files, so every write there fails as on a full disk): the learner warns and trains on, counts
// the failures, and writes again once the folder is back; the run reaches its budget with no
// restart.
TEST(Supervision, ALearnerTrainsOnThroughCheckpointsAndSnapshotsItCannotWrite) {
  const std::string d = testing::FreshDir("supervision", "disk");
  const std::string out = d + "/run";
  Proc train(Train(out, 187, 6000,
                   {"service.actors=2", "service.checkpoint_seconds=1", "train.eval_interval=500",
                    "train.eval_episodes=10", "learner.replay_capacity=20000"}),
             d + "/t.out", d + "/t.err");
  const auto wait_for = [&](const std::function<bool()>& done, double seconds) {
    for (int k = 0; k < int(seconds * 20) && train.running() && !done(); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return done();
  };
  const auto has_checkpoint = [&] {
    std::error_code ec;
    for (const auto& f : fs::directory_iterator(out + "/checkpoints", ec))
      if (f.path().extension() == ".ddq") return true;
    return false;
  };
  ASSERT_TRUE(wait_for([&] { return has_checkpoint() && fs::exists(out + "/snapshots"); }, 120))
      << train.err();
  for (const char* dir : {"checkpoints", "snapshots"}) {
    fs::rename(out + "/" + dir, out + "/" + dir + ".away");
    std::ofstream(out + "/" + dir) << "not a folder\n";
  }
  const auto warned = [&](const std::string& what) {
    return
        [&, what] { return ReadFile(out + "/logs/learner.log").find(what) != std::string::npos; };
  };
  EXPECT_TRUE(wait_for(warned("a checkpoint is tried again"), 30)) << train.err();
  EXPECT_TRUE(wait_for(warned("the eval point's snapshot is not kept"), 30)) << train.err();
  for (const char* dir : {"checkpoints", "snapshots"}) {
    fs::remove(out + "/" + dir);
    fs::rename(out + "/" + dir + ".away", out + "/" + dir);
  }
  ASSERT_TRUE(train.Wait(300)) << train.err();
  EXPECT_EQ(train.exit_code(), 0) << train.err();
  const nlohmann::json j = Summary(train);
  EXPECT_EQ(j.value("episodes", 0), 6000) << j.dump();
  EXPECT_EQ(j["restarts"].value("learner", -1), 0) << j.dump();
  EXPECT_TRUE(fs::exists(out + "/checkpoints/ckpt-000006000.ddq"));
  // The learner's rows count the writes that failed.
  uint64_t failures = 0;
  std::stringstream rows(ReadFile(out + "/metrics.jsonl"));
  for (std::string line; std::getline(rows, line);) {
    const auto row = nlohmann::json::parse(line, nullptr, false);
    if (row.is_object() && row.contains("write_failures"))
      failures = std::max(failures, row["write_failures"].get<uint64_t>());
  }
  EXPECT_GE(failures, 2u);
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
