// `ddq train`'s supervisor as library code: the progress line, the run file's handshake, and a
// whole short run supervised in-process (the children are the built ddq binary).
#include "supervisor/train_supervisor.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/security/pki.h"
#include "tests/proc_util.h"
#include "training.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;

TEST(TrainSupervisor, TheProgressLineCountsTheEtaFromTheEpisodesDoneHere) {
  wire::LearnerStatus s;
  s.episodes(500);
  s.episode_budget(1000);
  s.actors_seen(2);
  // A resumed run: 100 episodes were done before; 400 in 40 s here, so 500 more take 50 s.
  const std::string line = ProgressLine(s, 40.0, 100);
  EXPECT_NE(line.find("episode 500/1000"), std::string::npos) << line;
  EXPECT_NE(line.find("actors 2"), std::string::npos) << line;
  EXPECT_NE(line.find("ETA 50s"), std::string::npos) << line;
  EXPECT_EQ(line.find("eval@"), std::string::npos) << line;  // no evaluation yet
  // Nothing done yet: no ETA to give.
  EXPECT_NE(ProgressLine(s, 40.0, 500).find("ETA 0s"), std::string::npos);
}

TEST(TrainSupervisor, TheRunFileIsTheLearnersOwnOrNothing) {
  const std::string d = testing::FreshDir("supervisor", "runfile");
  const std::string path = d + "/run.json";
  EXPECT_FALSE(ReadRunFile(path, 123).has_value());  // not written yet
  std::ofstream(path) << R"({"pid": 123, "run_id": "r1", "learner_id": "00000000000000ff"})";
  const auto r = ReadRunFile(path, 123);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->run_id, "r1");
  EXPECT_EQ(r->learner_id, 255u);
  EXPECT_FALSE(ReadRunFile(path, 124).has_value());  // an earlier learner's
  std::ofstream(path) << R"({"pid": 123, "run_id": )";
  EXPECT_FALSE(ReadRunFile(path, 123).has_value());  // half a file
  fs::remove_all(d);
}

// A whole run: the learner names the run, two actors join it, and the run ends at its budget
// with the learner's final status in the summary and nothing left running.
TEST(TrainSupervisor, SupervisesAShortRunToItsBudget) {
  const std::string d = testing::FreshDir("supervisor", "run");
  TrainPlan plan;
  plan.cfg =
      LoadConfig("", {"dds.domain=196", "run.arenas=4", "learner.learning_starts=500",
                      "learner.planning_steps=1", "train.eval_episodes=10", "train.eval_interval=0",
                      "train.episodes=60", "train.progress_seconds=1"});
  plan.cfg.service.actors = 2;
  plan.out = d + "/run";
  plan.model_server = false;
  plan.program = testing::DdqBinary();
  std::atomic<bool> stop{false};
  const TrainOutcome r = SuperviseTrain(plan, &stop);
  EXPECT_EQ(r.failure, "");
  EXPECT_FALSE(r.stopped);
  EXPECT_EQ(r.summary["episodes"], 60);
  EXPECT_EQ(r.summary["state"], "finished");
  EXPECT_EQ(r.summary["actors"], 2);
  EXPECT_EQ(r.summary["out"], plan.out);
  EXPECT_FALSE(r.summary.contains("model_server"));
  EXPECT_TRUE(fs::exists(plan.out + "/final.ddq"));
  EXPECT_TRUE(fs::exists(plan.out + "/run.json"));
  // Secure by default: the run made its own PKI, and every child joined with it.
  EXPECT_EQ(r.summary["dds_security"], Name(DdqConfig{}.dds.protection));
  EXPECT_EQ(pki::MissingPkiFile(plan.out + "/pki"), "");
  EXPECT_EQ(fs::status(plan.out + "/pki").permissions() & fs::perms::all, fs::perms::owner_all);
  EXPECT_EQ(fs::status(plan.out + "/pki/ca.key.pem").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  const std::string launch = testing::ReadFile(plan.out + "/launch.yaml");
  EXPECT_NE(launch.find("security_dir: \"" + fs::absolute(plan.out + "/pki").string() + "\""),
            std::string::npos)
      << launch;
  // A resumed run reuses the PKI: the same CA, and the run goes on to its new budget.
  const std::string ca = testing::ReadFile(plan.out + "/pki/ca.cert.pem");
  plan.cfg.train.episodes = 90;
  const TrainOutcome resumed = SuperviseTrain(plan, &stop);
  EXPECT_EQ(resumed.failure, "");
  EXPECT_EQ(resumed.summary["episodes"], 90);
  EXPECT_EQ(testing::ReadFile(plan.out + "/pki/ca.cert.pem"), ca);
  fs::remove_all(d);
}

// A run's PKI with a file missing is not replaced by a new CA (which would shut out whatever
// holds the old one): the start is refused, naming the file.
TEST(TrainSupervisor, AnIncompleteRunPkiIsRefusedNotReplaced) {
  const std::string d = testing::FreshDir("supervisor", "pki");
  EnsureRunPki(d + "/pki", 196);
  const std::string ca = testing::ReadFile(d + "/pki/ca.cert.pem");
  EnsureRunPki(d + "/pki", 196);  // complete: reused
  EXPECT_EQ(testing::ReadFile(d + "/pki/ca.cert.pem"), ca);
  fs::remove(d + "/pki/actor.key.pem");
  try {
    EnsureRunPki(d + "/pki", 196);
    ADD_FAILURE() << "an incomplete PKI was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("actor.key.pem is missing"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(testing::ReadFile(d + "/pki/ca.cert.pem"), ca);
  fs::remove_all(d);
}

// A death is restarted after the backoff, doubled for each earlier death in the window and at
// most 30 s; more deaths in the window than the limit are a crash loop; deaths that have left
// the window no longer count.
TEST(TrainSupervisor, RestartsBackOffAndACrashLoopIsCountedInItsWindow) {
  ServiceDef p;
  p.restart_limit = 3;
  p.restart_window_seconds = 60;
  p.restart_backoff_seconds = 10;
  std::deque<std::chrono::steady_clock::time_point> deaths;
  const auto t0 = std::chrono::steady_clock::now();
  const auto at = [&](double s) {
    return t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(s));
  };
  EXPECT_EQ(RestartDelay(&deaths, at(0), p), 10.0);
  EXPECT_EQ(RestartDelay(&deaths, at(5), p), 20.0);
  EXPECT_EQ(RestartDelay(&deaths, at(10), p), 30.0);  // 40, at most 30
  EXPECT_FALSE(RestartDelay(&deaths, at(20), p).has_value()) << "a 4th death within 60 s";
  // Long after: the old deaths have left the window.
  deaths.clear();
  EXPECT_EQ(RestartDelay(&deaths, at(0), p), 10.0);
  EXPECT_EQ(RestartDelay(&deaths, at(100), p), 10.0);
  EXPECT_EQ(deaths.size(), 1u);
  p.restart_limit = 0;  // never restart
  EXPECT_FALSE(RestartDelay(&deaths, at(200), p).has_value());
}

TEST(TrainSupervisor, TheStopMessageNamesOnlyACheckpointThatExists) {
  const std::string d = testing::FreshDir("supervisor", "ckpt_note");
  EXPECT_EQ(CheckpointNote(d), "no checkpoint was written: a new start begins afresh");
  fs::create_directories(d + "/checkpoints");
  std::ofstream(d + "/checkpoints/ckpt-000001000.ddq") << "x";
  std::ofstream(d + "/checkpoints/ckpt-000004000.ddq") << "x";
  std::ofstream(d + "/checkpoints/ckpt-000009000.ddq.tmp.1.2") << "x";  // half written
  EXPECT_EQ(CheckpointNote(d), "the newest checkpoint is " + d + "/checkpoints/ckpt-000004000.ddq");
  fs::remove_all(d);
}

TEST(TrainSupervisor, TheCoresAreSplitIntoLearnersFirstAndActorsByTheWrittenRule) {
  const auto split = [](int cores) {
    const CoreSplit s = SplitCores(cores);
    return std::make_pair(s.learners, s.actors);
  };
  EXPECT_EQ(split(1), std::make_pair(1, 1));  // they share the one core
  EXPECT_EQ(split(2), std::make_pair(1, 1));
  EXPECT_EQ(split(3), std::make_pair(1, 2));
  EXPECT_EQ(split(4), std::make_pair(2, 2));
  EXPECT_EQ(split(8), std::make_pair(4, 4));
  EXPECT_EQ(split(32), std::make_pair(4, 28));  // 4 members: a 128-batch's 32 columns each
  EXPECT_EQ(split(128), std::make_pair(4, 124));
}

TEST(TrainSupervisor, APlanWithoutActorsIsRefused) {
  TrainPlan plan;
  plan.cfg.service.actors = 0;
  plan.out = testing::FreshDir("supervisor", "none");
  std::atomic<bool> stop{false};
  EXPECT_THROW(SuperviseTrain(plan, &stop), ConfigError);
}

}  // namespace
}  // namespace ddq::cli
