#include "learner/trainer.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/io/snapshot_io.h"
#include "core/policy/policy.h"
#include "learner/agent_state.h"
#include "learner/study.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {
namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) {
  const std::string dir = ddq::testing::ScratchDir() + "/ddq_trainer_test_" + name;
  fs::remove_all(dir);
  return dir;
}

std::string ReadAll(const std::string& path) {
  std::ifstream f(path);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

DdqConfig Config(int episodes, std::vector<std::string> extra = {}) {
  std::vector<std::string> sets = {"run.arenas=4",
                                   "learner.learning_starts=500",
                                   "learner.model_warmup_updates=20",
                                   "learner.planning_steps=2",
                                   "learner.epsilon_decay_episodes=40",
                                   "train.eval_interval=0",
                                   "train.eval_episodes=4",
                                   "train.checkpoint_interval=16",
                                   "train.episodes=" + std::to_string(episodes)};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return LoadConfig("", sets);
}

TEST(Trainer, EpsilonFallsLinearlyToItsFloor) {
  DdqConfig cfg = Config(8, {"learner.epsilon_start=1", "learner.epsilon_end=0.1",
                             "learner.epsilon_decay_episodes=8"});
  SyncTrainer t(cfg, "");
  EXPECT_DOUBLE_EQ(t.Epsilon(), 1.0);
  t.Run(nullptr, nullptr);  // 8 episodes: the end of the decay
  EXPECT_NEAR(t.Epsilon(), 0.1, 1e-12);
}

TEST(Trainer, LearningRateDecaysLinearlyWhenAsked) {
  DdqConfig cfg = Config(8, {"learner.learning_rate=0.001", "learner.learning_rate_end=0.0002",
                             "learner.learning_rate_decay_episodes=8"});
  EXPECT_DOUBLE_EQ(QLearningRate(cfg.learner, 0), 0.001);
  EXPECT_NEAR(QLearningRate(cfg.learner, 4), 0.0006, 1e-12);
  EXPECT_NEAR(QLearningRate(cfg.learner, 100), 0.0002, 1e-12);
  SyncTrainer t(cfg, "");
  t.Run(nullptr, nullptr);  // the optimizer follows the schedule
  EXPECT_LT(t.agent().q().optimizer().learning_rate(), 0.001);
  EXPECT_GE(t.agent().q().optimizer().learning_rate(), 0.0002);
  // 0 decay episodes: constant.
  cfg.learner.learning_rate_decay_episodes = 0;
  EXPECT_DOUBLE_EQ(QLearningRate(cfg.learner, 1000), 0.001);
}

TEST(Trainer, TheStepSizeFollowsTheBatchWhenAsked) {
  DdqConfig cfg = Config(8, {"learner.learning_rate=0.001", "learner.learning_rate_end=0.0002",
                             "learner.learning_rate_decay_episodes=8", "learner.batch_size=512",
                             "learner.learning_starts=512", "learner.lr_reference_batch=128"});
  EXPECT_DOUBLE_EQ(QLearningRate(cfg.learner, 0), 0.001);  // none, the default
  cfg.learner.lr_batch_scaling = LrBatchScaling::kSqrt;
  EXPECT_NEAR(QLearningRate(cfg.learner, 0), 0.002, 1e-12);
  EXPECT_NEAR(QLearningRate(cfg.learner, 100), 0.0004, 1e-12);
  cfg.learner.lr_batch_scaling = LrBatchScaling::kLinear;
  EXPECT_NEAR(QLearningRate(cfg.learner, 4), 4 * 0.0006, 1e-12);
  // The keys are the config's, with their words.
  const DdqConfig loaded = LoadConfig("", {"learner.lr_batch_scaling=sqrt"});
  EXPECT_EQ(loaded.learner.lr_batch_scaling, LrBatchScaling::kSqrt);
  EXPECT_THROW(LoadConfig("", {"learner.lr_batch_scaling=cubic"}), ConfigError);
}

TEST(Study, ClimbLevelsSpanDqnsCurveAndRunsAreTimedAgainstThem) {
  // DQN climbs -100 -> -50 over 101 episodes, then falls back; a faster run climbs twice as fast.
  std::vector<EpisodeRecord> dqn, fast;
  for (int e = 1; e <= 150; ++e) {
    dqn.push_back({uint64_t(e), e <= 101 ? -100.0 + 0.5 * (e - 1) : -60.0});
    fast.push_back({uint64_t(e), std::min(-50.0, -100.0 + 1.0 * (e - 1))});
  }
  const std::vector<double> levels = ClimbLevels(dqn, 1, {0.0, 0.5, 1.0});
  ASSERT_EQ(levels.size(), 3u);
  EXPECT_DOUBLE_EQ(levels[0], -100.0);
  EXPECT_DOUBLE_EQ(levels[1], -75.0);
  EXPECT_DOUBLE_EQ(levels[2], -50.0);  // the best, not the last
  EXPECT_EQ(EpisodesToReach(dqn, 1, levels[1]), 51u);
  EXPECT_EQ(EpisodesToReach(fast, 1, levels[1]), 26u);
  EXPECT_EQ(EpisodesToReach(fast, 1, levels[2]), 51u);
  // With a window, the first full window is the start; a history shorter than it has no levels.
  const std::vector<double> w = ClimbLevels(dqn, 10, {0.0});
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NEAR(w[0], -100.0 + 0.5 * 4.5, 1e-9);
  EXPECT_TRUE(
      ClimbLevels(std::vector<EpisodeRecord>(dqn.begin(), dqn.begin() + 5), 10, {0.5}).empty());
  // Rewards for which first + (best - first) rounds above best: the 100% level is still one that
  // the curve reaches, at its best.
  const std::vector<EpisodeRecord> odd = {{1, -199.88940061975697},
                                          {2, -80.0299167076943},
                                          {3, -96.91023893015888},
                                          {4, -62.86132610550224},
                                          {5, -64.57461789714847}};
  const std::vector<double> top = ClimbLevels(odd, 1, {1.0});
  ASSERT_EQ(top.size(), 1u);
  EXPECT_EQ(top[0], MovingAverage(odd, 1)[3]);
  EXPECT_EQ(EpisodesToReach(odd, 1, top[0]), 4u);
}

TEST(Study, MeanEvaluationAveragesOnlyThePointsFromTheGivenEpisode) {
  std::vector<EvalPoint> evals;
  for (int k = 1; k <= 4; ++k) {
    EvalPoint p;
    p.episode = uint64_t(1000 * k);
    p.metrics.episodes = 100;
    p.metrics.achievement_rate = 0.1 * k;  // 0.1, 0.2, 0.3, 0.4
    p.metrics.agent_collisions = k;
    p.metrics.object_collisions = 2.0 * k;
    p.metrics.mean_reward = -10.0 * k;
    evals.push_back(p);
  }
  const EvalMetrics late = MeanEvaluation(evals, 2000);  // 2000 itself counts
  EXPECT_EQ(late.episodes, 3);
  EXPECT_NEAR(late.achievement_rate, 0.3, 1e-12);
  EXPECT_NEAR(late.agent_collisions, 3.0, 1e-12);
  EXPECT_NEAR(late.object_collisions, 6.0, 1e-12);
  EXPECT_NEAR(late.mean_reward, -30.0, 1e-12);
  EXPECT_EQ(MeanEvaluation(evals, 4001).episodes, 0);
  EXPECT_EQ(MeanEvaluation({}, 0).episodes, 0);
}

// train.eval_suite: the trainer evaluates on the suite's families (validation draws, the
// episodes shared among them) instead of the training world; a suite it cannot read stops the
// start.
TEST(Trainer, EvalSuiteEvaluatesOnTheSuitesFamilies) {
  const std::string dir = FreshDir("eval_suite");
  fs::create_directories(dir);
  const std::string suite = dir + "/suite.yaml";
  std::ofstream(suite) << "families:\n  gate: {}\n  open:\n    arena: {family_gate: 0, "
                          "family_none: 1}\n";
  SyncTrainer trainer(Config(8, {"train.eval_suite=" + suite}), "");
  const EvalMetrics m = trainer.Evaluate(5, EvalSplit::kValidation);
  EXPECT_EQ(m.episodes, 6);  // 3 a family
  GreedyController greedy(trainer.agent().q().q());
  const EvalMetrics direct =
      EvaluateOnSuite(LoadSuite(Config(8).arena, suite), greedy, 5, EvalSplit::kValidation);
  EXPECT_EQ(m.mean_reward, direct.mean_reward);
  EXPECT_EQ(m.achievement_rate, direct.achievement_rate);
  SyncTrainer plain(Config(8), "");
  EXPECT_EQ(plain.Evaluate(5, EvalSplit::kValidation).episodes, 5);
  EXPECT_THROW(SyncTrainer(Config(8, {"train.eval_suite=" + dir + "/none.yaml"}), ""), ConfigError);
}

TEST(Trainer, EvaluationPointsKeepEveryMetricThroughACheckpoint) {
  // A resumed run's evaluation points come back from the checkpoint; none of their metrics may
  // come back as 0.
  EvalMetrics e;
  e.episodes = 100;
  e.achievement_rate = 0.91;
  e.agent_collisions = 0.11;
  e.object_collisions = 0.8;
  e.obstacle_collisions = 0.17;
  e.wall_collisions = 0.02;
  e.mean_reward = -53.5;
  e.mean_final_distance = 0.126;
  pb::EvalMetrics p;
  EvalToProto(e, &p);
  pb::EvalMetrics parsed;
  ASSERT_TRUE(parsed.ParseFromString(p.SerializeAsString()));
  const EvalMetrics back = EvalFromProto(parsed);
  EXPECT_EQ(back.episodes, 100);
  EXPECT_DOUBLE_EQ(back.achievement_rate, 0.91);
  EXPECT_DOUBLE_EQ(back.agent_collisions, 0.11);
  EXPECT_DOUBLE_EQ(back.object_collisions, 0.8);
  EXPECT_DOUBLE_EQ(back.obstacle_collisions, 0.17);
  EXPECT_DOUBLE_EQ(back.wall_collisions, 0.02);
  EXPECT_DOUBLE_EQ(back.mean_reward, -53.5);
  EXPECT_DOUBLE_EQ(back.mean_final_distance, 0.126);
}

TEST(Trainer, EveryEvalMetricHasItsSnapshotFieldAndASummary) {
  // One table (EvalMetricFields) maps every metric; each must have a pb::EvalMetrics double of
  // its name, distinct members, and a summary that is the mean of its per-episode values.
  std::set<std::string> names;
  EpisodeStats a, b;
  a.achieved = true, a.agent_collisions = 2, a.object_collisions = 1, a.obstacle_collisions = 3;
  a.wall_collisions = 1, a.total_reward = -40, a.final_distance = 0.5f;
  b.total_reward = -60, b.final_distance = 1.5f;
  const EvalMetrics m = Summarise({a, b});
  for (const EvalMetricField& f : EvalMetricFields()) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    const auto* fd = pb::EvalMetrics::descriptor()->FindFieldByName(f.name);
    ASSERT_NE(fd, nullptr) << f.name << " has no pb::EvalMetrics field";
    EXPECT_EQ(fd->cpp_type(), google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) << f.name;
    EXPECT_DOUBLE_EQ(m.*f.field, (f.of_episode(a) + f.of_episode(b)) / 2) << f.name;
  }
  EXPECT_EQ(names.size(), 7u);
  EXPECT_DOUBLE_EQ(m.achievement_rate, 0.5);
  EXPECT_DOUBLE_EQ(m.mean_reward, -50.0);
}

// Regressions (tests/fuzz, fuzz_checkpoint): checkpoints that pass the envelope's checksum but
// hold a bad optimiser state or a replay action outside the network's outputs. The first
// escaped RestoreCheckpoint as a plain std::runtime_error, past callers that catch
// SnapshotError; the second was restored, and the next Q update threw std::out_of_range.
TEST(Trainer, RestoreRefusesACorruptOptimiserOrReplayAsASnapshotError) {
  SyncTrainer t(Config(8, {"run.arenas=1", "learner.learning_starts=4", "learner.batch_size=4",
                           "learner.model_batch_size=4", "learner.replay_capacity=64"}),
                "");
  for (int k = 0; k < 20; ++k) t.Step();
  const pb::Checkpoint good = t.MakeCheckpoint();
  pb::Checkpoint bad_adam = good;
  bad_adam.mutable_q()->set_adam(1, -1.0f);  // a step-count chunk
  EXPECT_THROW(t.RestoreCheckpoint(bad_adam), SnapshotError);
  pb::Checkpoint bad_action = good;
  std::string replay = bad_action.replay();
  // Slot 0's action: the action column sits before the capacity x StaticRectSet rectangles.
  const int capacity = t.config().learner.replay_capacity;
  const size_t action0 =
      replay.size() - size_t(capacity) * sizeof(StaticRectSet) - size_t(capacity) * sizeof(int32_t);
  const int32_t huge = 1 << 30;
  std::memcpy(&replay[action0], &huge, sizeof(huge));
  bad_action.set_replay(replay);
  try {
    t.RestoreCheckpoint(bad_action);
    ADD_FAILURE() << "a replay action of 2^30 was restored";
  } catch (const SnapshotError& e) {
    EXPECT_NE(std::string(e.what()).find("action 1073741824"), std::string::npos) << e.what();
  }
  t.RestoreCheckpoint(good);  // and the good one still restores
  t.Step();
}

TEST(Trainer, ResumeIsBitExact) {
  // Unbroken: 48 episodes.
  SyncTrainer whole(Config(48), "");
  whole.Run(nullptr, nullptr);
  // Broken: 24 episodes, checkpoint, a new process-equivalent trainer resumes to 48.
  const std::string dir = FreshDir("resume");
  {
    SyncTrainer first(Config(24), dir);
    first.Run(nullptr, nullptr);
  }
  SyncTrainer second(Config(48), dir);
  std::vector<std::string> log;
  ASSERT_TRUE(second.Resume([&](const std::string& m) { log.push_back(m); }));
  EXPECT_EQ(second.episodes(), 24u);
  second.Run(nullptr, nullptr);
  EXPECT_EQ(second.agent().q().q().FlattenParams(), whole.agent().q().q().FlattenParams());
  EXPECT_EQ(second.agent().q().target().FlattenParams(),
            whole.agent().q().target().FlattenParams());
  EXPECT_EQ(second.agent().model()->transition().FlattenParams(),
            whole.agent().model()->transition().FlattenParams());
  ASSERT_EQ(second.history().size(), whole.history().size());
  for (size_t k = 0; k < whole.history().size(); ++k)
    ASSERT_EQ(second.history()[k].total_reward, whole.history()[k].total_reward) << k;
  EXPECT_EQ(second.env_steps(), whole.env_steps());
}

TEST(Trainer, EarlyStoppingEndsAfterEvaluationsStopImprovingAndBestHoldsTheBest) {
  // Evaluate every 4 episodes (one batch of 4 arenas) on 4 validation layouts; stop after 2
  // evaluations in a row that do not beat the best.
  const DdqConfig cfg = Config(400, {"train.eval_interval=4", "train.early_stop_evals=2"});
  const std::string dir = FreshDir("early_stop");
  SyncTrainer t(cfg, dir + "/checkpoints", SnapshotFiles{dir + "/best.ddq", ""});
  t.Run(nullptr, nullptr);
  ASSERT_TRUE(t.stopped_early());
  EXPECT_LT(t.episodes(), 400u);
  const std::vector<EvalPoint>& evals = t.evals();
  const int best = BestEvalIndex(evals);
  ASSERT_GE(best, 0);
  EXPECT_EQ(int(evals.size()) - 1 - best, 2);  // stopped at the first chance, not later
  EXPECT_EQ(evals.back().episode, t.episodes());
  // best.ddq is the best evaluation's policy, with that evaluation inside.
  const pb::Snapshot b = ReadSnapshot(dir + "/best.ddq");
  EXPECT_EQ(b.episodes(), evals[size_t(best)].episode);
  EXPECT_DOUBLE_EQ(b.eval().mean_reward(), evals[size_t(best)].metrics.mean_reward);
  // A resumed run that had stopped early trains no further.
  SyncTrainer again(cfg, dir + "/checkpoints");
  ASSERT_TRUE(again.Resume([](const std::string&) {}));
  again.Run(nullptr, nullptr);
  EXPECT_EQ(again.episodes(), t.episodes());
  // Without early stopping the same run trains its budget.
  SyncTrainer whole(Config(40, {"train.eval_interval=4"}), "");
  whole.Run(nullptr, nullptr);
  EXPECT_FALSE(whole.stopped_early());
  EXPECT_EQ(whole.episodes(), 40u);
}

TEST(Trainer, StopRequestEndsAtAnEpisodeBoundaryWithACheckpoint) {
  const std::string dir = FreshDir("stop");
  SyncTrainer t(Config(400, {"train.progress_seconds=0"}), dir);
  std::atomic<bool> stop{false};
  t.Run(&stop, [&](const Progress& p) {
    if (p.episode >= 8) stop = true;
  });
  EXPECT_EQ(t.episodes(), 8u);  // two batches of 4 arenas, then the stop
  const auto files = ListCheckpoints(dir);
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0], CheckpointPath(dir, 8));
  SyncTrainer resumed(Config(400), dir);
  ASSERT_TRUE(resumed.Resume([](const std::string&) {}));
  EXPECT_EQ(resumed.episodes(), 8u);
}

// A 32-episode run into `dir`, which checkpoints at 16 and 32; the files, newest first.
std::vector<std::string> TrainWithTwoCheckpoints(const std::string& dir) {
  SyncTrainer(Config(32), dir).Run(nullptr, nullptr);
  return ListCheckpoints(dir);
}

TEST(Trainer, CorruptLatestCheckpointFallsBackToThePreviousOne) {
  const std::string dir = FreshDir("corrupt");
  const auto files = TrainWithTwoCheckpoints(dir);
  ASSERT_EQ(files.size(), 2u);
  {
    std::fstream f(files[0], std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x5a');
  }
  SyncTrainer t(Config(48), dir);
  std::vector<std::string> log;
  ASSERT_TRUE(t.Resume([&](const std::string& m) { log.push_back(m); }));
  EXPECT_EQ(t.episodes(), 16u);
  ASSERT_GE(log.size(), 2u);
  EXPECT_NE(log[0].find(files[0]), std::string::npos) << log[0];  // says which file was bad
}

// A newest checkpoint whose envelope is sound but whose payload is not a checkpoint: skipped
// for the previous one, with the reason.
TEST(Trainer, AnUnparsableNewestPayloadFallsBackToThePreviousOne) {
  const std::string dir = FreshDir("unparsable");
  const auto files = TrainWithTwoCheckpoints(dir);
  ASSERT_EQ(files.size(), 2u);
  WriteEnvelope(files[0], kCheckpointKind, std::string(64, '\xff'));  // a valid envelope
  SyncTrainer t(Config(48), dir);
  std::vector<std::string> log;
  ASSERT_TRUE(t.Resume([&](const std::string& m) { log.push_back(m); }));
  EXPECT_EQ(t.episodes(), 16u);
  ASSERT_GE(log.size(), 2u);
  EXPECT_NE(log[0].find(files[0]), std::string::npos) << log[0];
  EXPECT_NE(log[0].find("does not parse"), std::string::npos) << log[0];
}

// A newest checkpoint that parses but does not restore (a corrupt optimiser state, written
// with a valid checksum): skipped for the previous one. When no checkpoint is usable, the
// resume fails and names them, rather than start over where they are.
TEST(Trainer, ANewestCheckpointThatDoesNotRestoreFallsBackAndNoneUsableIsAnError) {
  const std::string dir = FreshDir("norestore");
  const auto files = TrainWithTwoCheckpoints(dir);
  ASSERT_EQ(files.size(), 2u);
  const auto spoil = [](const std::string& path) {
    pb::Checkpoint c;
    ASSERT_TRUE(c.ParseFromString(ReadEnvelope(path, kCheckpointKind)));
    c.mutable_q()->set_adam(1, -1.0f);  // a step-count chunk
    WriteEnvelope(path, kCheckpointKind, c.SerializeAsString());
  };
  spoil(files[0]);
  {
    SyncTrainer t(Config(48), dir);
    std::vector<std::string> log;
    ASSERT_TRUE(t.Resume([&](const std::string& m) { log.push_back(m); }));
    EXPECT_EQ(t.episodes(), 16u);
    ASSERT_GE(log.size(), 2u);
    EXPECT_NE(log[0].find(files[0]), std::string::npos) << log[0];
    EXPECT_NE(log[0].find("does not restore"), std::string::npos) << log[0];
  }
  spoil(files[1]);
  SyncTrainer t(Config(48), dir);
  try {
    t.Resume([](const std::string&) {});
    ADD_FAILURE() << "a resume with no usable checkpoint went on";
  } catch (const SnapshotError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("none is usable"), std::string::npos) << what;
    EXPECT_NE(what.find(files[0]), std::string::npos) << what;
    EXPECT_NE(what.find(files[1]), std::string::npos) << what;
  }
}

TEST(Trainer, ResumeRefusesADifferentConfig) {
  const std::string dir = FreshDir("mismatch");
  {
    SyncTrainer t(Config(16), dir);
    t.Run(nullptr, nullptr);
  }
  SyncTrainer other(Config(32, {"learner.discount=0.95"}), dir);
  try {
    other.Resume([](const std::string&) {});
    FAIL() << "resumed under another discount";
  } catch (const ConfigError& e) {
    // The message names the key and both values, so the user knows what to put back.
    EXPECT_NE(std::string(e.what()).find("learner.discount: 0.9 -> 0.95"), std::string::npos)
        << e.what();
  }
  // Only the run-defining fields count: a longer budget resumes.
  SyncTrainer longer(Config(32), dir);
  EXPECT_TRUE(longer.Resume([](const std::string&) {}));
}

TEST(Study, ResumeChecksEveryRunBeforeTrainingAny) {
  const std::string out = FreshDir("study_resume");
  StudyOptions opt;
  opt.out_dir = out;
  opt.parallel = 1;
  opt.only = {"dqn_lr0.001_g0.9"};
  RunStudy(Config(8, {"learner.model_hidden=16"}), opt, nullptr);
  ASSERT_TRUE(fs::exists(out + "/dqn_lr0.001_g0.9/checkpoints"));
  const std::string dqn_config = ReadAll(out + "/dqn_lr0.001_g0.9/config.yaml");

  // The second invocation adds a run and changes the base: the DQN run, which cannot resume
  // under it, must be refused before the new DDQ run trains.
  opt.only = {"ddq_lr0.001_g0.9", "dqn_lr0.001_g0.9"};
  try {
    RunStudy(Config(16, {"learner.model_hidden=32"}), opt, nullptr);
    FAIL() << "the study resumed a run under another config";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("dqn_lr0.001_g0.9"), std::string::npos) << what;
    EXPECT_NE(what.find("learner.model_hidden: 16 -> 32"), std::string::npos) << what;
    EXPECT_EQ(what.find("ddq_lr0.001_g0.9:"), std::string::npos)
        << what;  // it has nothing to resume
  }
  EXPECT_FALSE(fs::exists(out + "/ddq_lr0.001_g0.9"));
  EXPECT_EQ(ReadAll(out + "/dqn_lr0.001_g0.9/config.yaml"), dqn_config);

  // Under the config it was trained with, the same invocation resumes the one and trains the other.
  const auto done = RunStudy(Config(16, {"learner.model_hidden=16"}), opt, nullptr);
  ASSERT_EQ(done.size(), 2u);
  for (const auto& r : done) EXPECT_TRUE(r.completed) << r.run.name;
}

TEST(Trainer, SnapshotLoadsAsAPolicyAndBadOnesAreRefused) {
  const std::string dir = FreshDir("snapshot");
  fs::create_directories(dir);
  SyncTrainer t(Config(8), "");
  t.Run(nullptr, nullptr);
  const std::string path = dir + "/final.ddq";
  WriteSnapshot(path, t.MakeSnapshot());
  const LoadedPolicy p = LoadPolicy(path);
  EXPECT_EQ(p.q.FlattenParams(), t.agent().q().q().FlattenParams());
  EXPECT_EQ(p.config.run.arenas, 4);
  // A wrongly shaped Q-network is refused, naming the layer.
  pb::Snapshot bad = t.MakeSnapshot();
  bad.mutable_q_network(0)->set_shape(1, 31);
  WriteSnapshot(path, bad);
  try {
    LoadPolicy(path);
    FAIL() << "wrong shape accepted";
  } catch (const SnapshotError& e) {
    EXPECT_NE(std::string(e.what()).find("q.0.weight"), std::string::npos) << e.what();
  }
}

// learner.q_layers stacks hidden layers of q_hidden units; the snapshot carries every layer and
// loads back as the same network, and a policy of another depth is refused.
TEST(Trainer, QLayersStackHiddenLayersThroughTheSnapshot) {
  const std::string dir = FreshDir("q_layers");
  fs::create_directories(dir);
  SyncTrainer t(Config(8, {"learner.q_layers=2", "learner.q_hidden=24"}), "");
  EXPECT_EQ(t.agent().q().q().sizes(), (std::vector<int>{kObsDim, 24, 24, 17}));
  t.Run(nullptr, nullptr);
  const std::string path = dir + "/final.ddq";
  WriteSnapshot(path, t.MakeSnapshot());
  const LoadedPolicy p = LoadPolicy(path);
  EXPECT_EQ(p.config.learner.q_layers, 2);
  EXPECT_EQ(p.q.sizes(), t.agent().q().q().sizes());
  EXPECT_EQ(p.q.FlattenParams(), t.agent().q().q().FlattenParams());
  // The snapshot's config says two hidden layers; its network with one is refused.
  pb::Snapshot bad = t.MakeSnapshot();
  bad.mutable_q_network()->RemoveLast();
  bad.mutable_q_network()->RemoveLast();
  WriteSnapshot(path, bad);
  EXPECT_THROW(LoadPolicy(path), SnapshotError);
}

// Snapshots written before learner.q_layers and arena.box_proximity_penalty existed have
// neither key; they load as they were trained (one hidden layer, no box ramp), although
// today's defaults differ.
TEST(Trainer, SnapshotWithoutLaterKeysLoadsAsItWasTrained) {
  const std::string dir = FreshDir("no_q_layers");
  fs::create_directories(dir);
  SyncTrainer t(
      Config(8, {"learner.q_layers=1", "learner.q_hidden=24", "arena.box_proximity_penalty=0"}),
      "");
  t.Run(nullptr, nullptr);
  pb::Snapshot old = t.MakeSnapshot();
  std::string yaml = old.config_yaml();
  // A file from before the two keys existed: neither line is in it.
  for (const std::string key : {"  q_layers: 1", "  box_proximity_penalty: 0"}) {
    const size_t at = yaml.find(key);
    ASSERT_NE(at, std::string::npos) << yaml;
    yaml.erase(at, yaml.find('\n', at) + 1 - at);
  }
  old.set_config_yaml(yaml);
  const std::string path = dir + "/old.ddq";
  WriteSnapshot(path, old);
  // The test means something only while today's defaults differ.
  ASSERT_EQ(LoadConfig("", {}).learner.q_layers, 2);
  ASSERT_GT(LoadConfig("", {}).arena.box_proximity_penalty, 0.0);
  const LoadedPolicy p = LoadPolicy(path);
  EXPECT_EQ(p.config.learner.q_layers, 1);
  EXPECT_EQ(p.config.arena.box_proximity_penalty, 0.0);
  EXPECT_EQ(p.q.sizes(), (std::vector<int>{kObsDim, 24, 17}));
  EXPECT_EQ(p.q.FlattenParams(), t.agent().q().q().FlattenParams());
}

// The CI study: a short DDQ run must learn: its greedy policy beats random play by a clear
// margin on the same evaluation seeds. Learning is the Release tree's to check: under ASan this
// one run took 310 s of the suite, and the trainer's memory safety is exercised by the other
// Trainer tests (resume, pinning, checkpoints) there.
TEST(Trainer, ShortTrainingBeatsRandomPlay) {
#if defined(DDQ_ASAN)
  GTEST_SKIP() << "learning quality is checked in the Release tree";
#endif
  DdqConfig cfg =
      LoadConfig("", {"train.episodes=1200", "train.eval_interval=0", "train.eval_episodes=50",
                      "learner.epsilon_decay_episodes=800", "learner.learning_starts=2000"});
  SyncTrainer t(cfg, "");
  t.Run(nullptr, nullptr);
  const EvalMetrics learned = t.Evaluate(50);
  RandomController random(7);
  const EvalMetrics rand = ddq::Evaluate(cfg.arena, random, 50);
  EXPECT_GT(learned.mean_reward, rand.mean_reward + 25.0)
      << "learned " << learned.mean_reward << " vs random " << rand.mean_reward;
  EXPECT_LT(learned.mean_final_distance, 0.6 * rand.mean_final_distance);
}

}  // namespace
}  // namespace ddq
