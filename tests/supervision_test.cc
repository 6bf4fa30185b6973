// `ddq train` supervises its children (docs/SERVICE.md, "Supervision"): a child that keeps
// dying ends the run, naming it and its log. The soak, where killed children are restarted and
// the run ends as an undisturbed one does, and a disk that fails are tests/soak_test.cc. Domain
// 186 belongs to this file.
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
using namespace testing;  // Proc, ReadFile, and the run's children (tests/train_children.h)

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
    // Killed once it has logged (its log's last lines are in the message): the log of its
    // current start is actor-1.log, then .1, .2.
    std::string log = out + "/logs/actor-1.log";
    if (kill > 0) log.append(1, '.').append(std::to_string(kill));
    for (int t = 0; t < 600 && train.running() && ReadFile(log).empty(); ++t)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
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

}  // namespace
}  // namespace ddq
