// `ddq train`, the main job, as a real process: it runs one learner and N actors to the
// budget and writes the study's layout; Ctrl-C stops every child with a final checkpoint; a
// failing child makes it exit non-zero naming the child. Domains 136-139 are this file's.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "proc_util.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using testing::DdqBinary;
using testing::Proc;

std::string TempDir(const std::string& name) { return testing::FreshDir("train", name); }

std::vector<std::string> TrainCmd(const std::string& out, int domain,
                                  const std::vector<std::string>& more) {
  std::vector<std::string> cmd = {DdqBinary(),
                                  "train",
                                  "--out",
                                  out,
                                  "--actors",
                                  "2",
                                  "--json",
                                  "--set",
                                  "dds.domain=" + std::to_string(domain),
                                  "run.arenas=4",
                                  "learner.learning_starts=500",
                                  "learner.planning_steps=1",
                                  "train.eval_episodes=10",
                                  "train.progress_seconds=1"};
  cmd.insert(cmd.end(), more.begin(), more.end());
  return cmd;
}

// Processes whose command line mentions `needle` (children left behind).
int ProcessesMentioning(const std::string& needle) {
  return int(testing::PidsWhoseCommandLine([&](const std::string& cmd) {
               return cmd.find(needle) != std::string::npos;
             }).size());
}

TEST(Train, RunsToTheBudgetAndWritesTheStudyLayout) {
  const std::string d = TempDir("budget");
  const std::string out = d + "/run";
  Proc train(TrainCmd(out, 136, {"train.episodes=120", "train.eval_interval=60"}), d + "/t.out",
             d + "/t.err");
  ASSERT_TRUE(train.Wait(300));
  ASSERT_EQ(train.exit_code(), 0) << train.err();
  const auto j = nlohmann::json::parse(train.out());
  EXPECT_EQ(j["episodes"], 120);
  EXPECT_EQ(j["state"], "finished");
  EXPECT_EQ(j["actors"], 2);
  EXPECT_EQ(j["actors_seen"], 2);
  EXPECT_EQ(j["batches_invalid"], 0);
  EXPECT_GT(j["q_updates"].get<uint64_t>(), 0u);
  EXPECT_EQ(j["eval"]["episode"], 120);
  // The status carries every evaluation metric, by the names ddq eval --json uses.
  for (const char* m :
       {"achievement_rate", "agent_collisions", "object_collisions", "obstacle_collisions",
        "wall_collisions", "mean_reward", "mean_final_distance"})
    EXPECT_TRUE(j["eval"].contains(m)) << m;
  // Every snapshot has a sha256sum file beside it.
  for (const char* f : {"final.ddq.sha256", "best.ddq.sha256"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  for (const char* f :
       {"config.yaml", "curve.csv", "eval.csv", "final.ddq", "best.ddq", "trajectory.png"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  EXPECT_FALSE(fs::is_empty(out + "/checkpoints"));
  // Each eval point's policy is kept, and the run's model server stored each one with the run's
  // id (docs/MODEL_SERVER.md).
  EXPECT_TRUE(fs::exists(out + "/snapshots/episode-000000060.ddq"));
  EXPECT_TRUE(fs::exists(out + "/snapshots/episode-000000120.ddq"));
  EXPECT_TRUE(j.contains("model_server")) << j.dump();
  const auto index = nlohmann::json::parse(testing::ReadFile(out + "/store/index.json"));
  ASSERT_EQ(index["snapshots"].size(), 2u) << index.dump();
  std::set<uint64_t> stored_episodes;
  for (const auto& e : index["snapshots"]) {
    stored_episodes.insert(e["episode"].get<uint64_t>());
    EXPECT_EQ(e["run_id"], index["snapshots"][0]["run_id"]);
    EXPECT_FALSE(e["run_id"].get<std::string>().empty());
    EXPECT_TRUE(e.contains("eval"));
  }
  EXPECT_EQ(stored_episodes, (std::set<uint64_t>{60, 120}));
  // Every snapshot names the program that wrote it, as `ddq --version` does.
  ASSERT_EQ(testing::Sh(DdqBinary() + " --version > " + d + "/version.txt"), 0);
  std::string version = testing::ReadFile(d + "/version.txt");
  while (!version.empty() && version.back() == '\n') version.pop_back();
  EXPECT_EQ(version.rfind("ddq ", 0), 0u) << version;
  for (const auto& e : index["snapshots"]) EXPECT_EQ(e["producer"], version);
  EXPECT_NE(testing::ReadFile(out + "/final.ddq").find(version), std::string::npos);
  // The run's files as it goes: progress rows, the status lines, the picture.
  for (const char* f : {"metrics.jsonl", "progress.csv", "curve.png", "logs/learner.log",
                        "logs/actor-0.log", "logs/actor-1.log"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  // One progress line format, from the launcher.
  EXPECT_NE(train.err().find("train: episode "), std::string::npos) << train.err();
  // The curve has every counted episode; the eval CSV both evaluations.
  const std::string curve = testing::ReadFile(out + "/curve.csv");
  EXPECT_EQ(std::count(curve.begin(), curve.end(), '\n'), 121);
  const std::string eval = testing::ReadFile(out + "/eval.csv");
  EXPECT_EQ(std::count(eval.begin(), eval.end(), '\n'), 3);
  EXPECT_EQ(ProcessesMentioning(out), 0);
  // The final snapshot is a policy `ddq eval` can load.
  Proc ev({DdqBinary(), "eval", "--snapshot", out + "/final.ddq", "--episodes", "5", "--json",
           "--episodes-csv", d + "/eps.csv"},
          d + "/e.out", d + "/e.err");
  ASSERT_TRUE(ev.Wait(120));
  EXPECT_EQ(ev.exit_code(), 0) << ev.err();
  const auto summary = nlohmann::json::parse(ev.out());
  EXPECT_EQ(summary["episodes"], 5);
  // One CSV row per episode; the rows add up to the summary.
  std::ifstream csv(d + "/eps.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("index,seed,achieved,total_reward,", 0), 0u) << line;
  int rows = 0, achieved = 0;
  std::string first_seed;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 10u) << line;
    if (rows == 0) first_seed = f[1];
    achieved += std::stoi(f[2]);
    ++rows;
  }
  EXPECT_EQ(rows, 5);
  EXPECT_NEAR(summary["achievement_rate"].get<double>(), achieved / 5.0, 1e-9);
  // ddq render drives a listed episode with the snapshot.
  Proc render({DdqBinary(), "render", "--snapshot", out + "/final.ddq", "--seed", first_seed,
               "--out", d + "/ep.png", "--json"},
              d + "/r.out", d + "/r.err");
  ASSERT_TRUE(render.Wait(60));
  EXPECT_EQ(render.exit_code(), 0) << render.err();
  EXPECT_EQ(nlohmann::json::parse(render.out())["seed"].get<uint64_t>(), std::stoull(first_seed));
  EXPECT_TRUE(fs::exists(d + "/ep.png"));
  fs::remove_all(d);
}

TEST(Train, CtrlCStopsEveryChildWithAFinalCheckpoint) {
  const std::string d = TempDir("sigint");
  const std::string out = d + "/run";
  Proc train(TrainCmd(out, 137, {"train.episodes=100000000", "service.checkpoint_seconds=0"}),
             d + "/t.out", d + "/t.err");
  // Wait until training is under way (the launcher prints progress lines every second).
  for (int k = 0; k < 600 && train.err().find("train: episode ") == std::string::npos; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_NE(train.err().find("train: episode "), std::string::npos) << train.err();
  EXPECT_FALSE(fs::exists(out + "/checkpoints"));  // none yet: only the final one is asked for
  // Twice within a second, as `timeout` delivers it (to the command, then to its process
  // group): one stop, not an abort that would leave the children without their final
  // checkpoint. (50 ms apart, so the two are never merged into one pending signal.)
  train.Signal(SIGINT);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  train.Signal(SIGINT);
  ASSERT_TRUE(train.Wait(120)) << train.err();
  EXPECT_EQ(train.exit_code(), 130) << train.err();
  ASSERT_TRUE(fs::exists(out + "/checkpoints"));
  EXPECT_FALSE(fs::is_empty(out + "/checkpoints"));
  EXPECT_TRUE(fs::exists(out + "/final.ddq")) << train.err();
  EXPECT_TRUE(fs::exists(out + "/curve.csv"));
  EXPECT_EQ(ProcessesMentioning(out), 0) << "a child outlived the launcher";
  const auto summary = nlohmann::json::parse(train.out());
  EXPECT_TRUE(summary["stopped"].get<bool>());
  EXPECT_EQ(summary["state"], "stopping")
      << "the summary should carry the learner's final (stopping) status";
  fs::remove_all(d);
}

// The run's model server dies mid-run: training goes on, the launcher starts it again on the
// same port, and the learner pushes what the store missed.
TEST(Train, TheModelServerCanDieMidRunAndTheStoreCatchesUp) {
  const std::string d = TempDir("server_down");
  const std::string out = d + "/run";
  Proc train(TrainCmd(out, 139, {"train.episodes=240", "train.eval_interval=40"}), d + "/t.out",
             d + "/t.err");
  const std::string index_path = out + "/store/index.json";
  auto stored = [&]() -> size_t {
    try {
      return nlohmann::json::parse(testing::ReadFile(index_path))["snapshots"].size();
    } catch (const std::exception&) {
      return 0;
    }
  };
  for (int k = 0; k < 1200 && stored() < 1; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_GE(stored(), 1u) << train.err();
  const auto address = nlohmann::json::parse(testing::ReadFile(out + "/model_server.json"));
  ASSERT_EQ(kill(address["pid"].get<pid_t>(), SIGKILL), 0);
  ASSERT_TRUE(train.Wait(300));
  ASSERT_EQ(train.exit_code(), 0) << train.err();
  EXPECT_NE(train.err().find("model server (pid " + std::to_string(address["pid"].get<pid_t>()) +
                             ") was killed by signal Killed; restarting it in"),
            std::string::npos)
      << train.err();
  EXPECT_EQ(nlohmann::json::parse(train.out())["restarts"]["model server"], 1);
  // Every eval point is in the store, once.
  const auto index = nlohmann::json::parse(testing::ReadFile(index_path));
  std::set<uint64_t> episodes;
  for (const auto& e : index["snapshots"]) episodes.insert(e["episode"].get<uint64_t>());
  EXPECT_EQ(episodes, (std::set<uint64_t>{40, 80, 120, 160, 200, 240})) << index.dump();
  EXPECT_EQ(index["snapshots"].size(), 6u);
  EXPECT_EQ(ProcessesMentioning(out), 0);
  fs::remove_all(d);
}

TEST(Train, AFailingChildIsNamedAndTheOthersAreStopped) {
  const std::string d = TempDir("fail");
  const std::string out = d + "/run";
  {
    Proc first(TrainCmd(out, 138, {"train.episodes=40", "train.eval_interval=0"}), d + "/1.out",
               d + "/1.err");
    ASSERT_TRUE(first.Wait(300));
    ASSERT_EQ(first.exit_code(), 0) << first.err();
  }
  // Same directory, another learning rate: the learner refuses the checkpoint and exits 2.
  Proc second(TrainCmd(out, 138, {"train.episodes=80", "learner.learning_rate=0.005"}),
              d + "/2.out", d + "/2.err");
  ASSERT_TRUE(second.Wait(120));
  EXPECT_EQ(second.exit_code(), 1);
  const std::string err = second.err();
  EXPECT_NE(err.find("train: learner (pid "), std::string::npos) << err;
  EXPECT_NE(err.find("exited with code 2"), std::string::npos) << err;
  EXPECT_NE(err.find("different config"), std::string::npos) << err;
  EXPECT_NE(err.find("start over with --fresh"), std::string::npos) << err;
  EXPECT_EQ(ProcessesMentioning(out), 0);
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
