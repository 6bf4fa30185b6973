// The learner and actors in one process, over real DDS (shared memory + loopback, a domain of
// the test's own): training through the service, and a rogue publisher that sends garbage on
// every training topic.
#include "learner/service/service.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include "actors/actor_node.h"
#include "actors/dds_actor.h"
#include "core/base/rng.h"
#include "core/dds/dds.h"
#include "core/dds/pinning.h"
#include "core/dds/wire_check.h"
#include "core/io/files.h"
#include "core/policy/q_policy.h"
#include "core/sim/layout.h"
#include "core/sim/vec_arena.h"
#include "tests/temp_tree.h"
#include "trainingPubSubTypes.h"
#include "wire_samples.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Domains 120-129 belong to this file (125: early stopping, 126: the shared-memory segment,
// 128: starts over earlier checkpoints, 129: an actor that waits)
// (fault_test.cc has 130-135 and 140): parallel ctest runs never hear each other.
DdqConfig SmallConfig(int domain, int episodes) {
  return LoadConfig(
      "", {"dds.domain=" + std::to_string(domain), "run.arenas=4",
           "train.episodes=" + std::to_string(episodes), "train.eval_interval=0",
           "train.eval_episodes=10", "learner.learning_starts=500", "learner.replay_capacity=20000",
           "learner.planning_steps=1", "service.checkpoint_seconds=0",
           "service.status_seconds=0.05", "train.progress_seconds=0"});
}

std::string TempDir(const std::string& name) {
  // Owned (removed when the test process ends) but not made: the commands given it make it.
  const std::string d = testing::OwnedDir(name);
  fs::remove_all(d);
  return d;
}

template <class Pred>
bool WaitFor(Pred pred, double seconds) {
  const auto t0 = Clock::now();
  while (std::chrono::duration<double>(Clock::now() - t0).count() < seconds) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

// Runs a learner and one actor until the learner finishes (the actor returns when the learner
// reports it has), and writes the learner's results.
void RunToTheEnd(ServiceLearner& learner, DdsActor& actor) {
  std::atomic<bool> stop_actor{false};
  std::thread learner_thread([&] { learner.Run(nullptr); });
  actor.Run(&stop_actor);
  learner_thread.join();
  learner.WriteResults();
}

TEST(Service, LearnerAndActorTrainOverDds) {
  const DdqConfig cfg = SmallConfig(120, 120);
  const std::string dir = TempDir("service_train");
  ServiceLearner learner(cfg, dir);
  DdsActor actor(cfg, 0, 1);
  RunToTheEnd(learner, actor);

  EXPECT_TRUE(learner.finished());
  EXPECT_TRUE(actor.counters().learner_finished);
  EXPECT_EQ(learner.history().size(), 120u);
  const wire::LearnerStatus& s = learner.last_status();
  EXPECT_EQ(s.state(), wire::LEARNER_FINISHED);
  EXPECT_EQ(s.batches_invalid(), 0u);
  EXPECT_EQ(s.batches_lost(), 0u);
  EXPECT_GT(s.q_updates(), 100u);
  EXPECT_GT(s.planning_updates(), 0u);
  // The samples-per-insert gate: never above the synchronous trainer's ratio (batch / 12 here),
  // and close to it once the run is going.
  const double target = double(cfg.learner.batch_size) / (3 * 4);
  EXPECT_LE(s.samples_per_insert(), target * 1.001);
  EXPECT_GT(s.samples_per_insert(), target * 0.5);
  // The actor swapped in new weights as the learner published them.
  EXPECT_GT(actor.counters().weights_received, 5u);
  EXPECT_EQ(actor.counters().weights_rejected, 0u);
  EXPECT_LE(actor.counters().batches_dropped, 1u);  // the one in flight when the budget ran out
  EXPECT_TRUE(fs::exists(dir + "/curve.csv"));
  EXPECT_TRUE(fs::exists(dir + "/final.ddq"));
  EXPECT_FALSE(fs::is_empty(dir + "/checkpoints"));
  fs::remove_all(dir);
}

TEST(Service, EarlyStoppingEndsTheRunOnTheValidationLayoutsWithThePlanningThread) {
  // `ddq train`'s learner with train.early_stop_evals and the planning thread on: the run ends
  // at its first chance after 2 evaluations that do not beat the best, far inside the budget,
  // and the actor hears that it finished.
  DdqConfig cfg = SmallConfig(125, 100000);
  cfg.train.eval_interval = 8;
  cfg.train.eval_episodes = 4;
  cfg.train.early_stop_evals = 2;
  cfg.learner.planning_thread = true;
  // Planning from the first Learn call: however slowly the learner runs next to its actor (under
  // TSan it trails the episode count by far), the thread has planned by the time the run stops.
  cfg.learner.model_warmup_updates = 0;
  const std::string dir = TempDir("service_early_stop");
  ServiceLearner learner(cfg, dir);
  DdsActor actor(cfg, 0, 1);
  RunToTheEnd(learner, actor);

  EXPECT_TRUE(learner.finished());
  EXPECT_TRUE(actor.counters().learner_finished);
  const std::vector<EvalPoint>& evals = learner.evals();
  const int best = BestEvalIndex(evals);
  ASSERT_GE(best, 0);
  EXPECT_EQ(int(evals.size()) - 1 - best, 2);  // stopped at the first chance, not later
  EXPECT_LT(learner.history().size(), 100000u);
  EXPECT_EQ(evals.back().episode, learner.history().size());
  EXPECT_GT(learner.last_status().planning_updates(), 0u);  // the thread planned
  EXPECT_TRUE(fs::exists(dir + "/best.ddq"));
  fs::remove_all(dir);
}

// Fast DDS's shared-memory segments in /dev/shm (not the port files) and their sizes.
std::map<std::string, uintmax_t> ShmSegments() {
  std::map<std::string, uintmax_t> out;
  for (const auto& e : fs::directory_iterator("/dev/shm")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("fastrtps_", 0) != 0 || name.find("port") != std::string::npos ||
        name.compare(name.size() - 3, 3, "_el") == 0)
      continue;
    std::error_code ec;
    const uintmax_t size = fs::file_size(e.path(), ec);
    if (!ec) out[name] = size;
  }
  return out;
}

TEST(Service, AParticipantsSharedMemorySegmentHasTheConfiguredSize) {
  // dds.shm_segment_kb reaches the transport: Fast DDS's 512 KB default stalled the transitions
  // channel on repairs (docs/SCALING.md, "Ingest"). 1,536 KiB here, a size no other test uses,
  // so a segment made by a test running alongside is not mistaken for this one.
  DdqConfig cfg = SmallConfig(126, 1);
  cfg.dds.shm_segment_kb = 1536;
  const auto before = ShmSegments();
  std::vector<uintmax_t> sizes;
  {
    dds::Participant p(cfg.dds, "shm-size-test");
    for (const auto& [name, size] : ShmSegments())
      if (!before.count(name)) sizes.push_back(size);
  }
  const uintmax_t want = 1536u * 1024u;
  // The segment is the configured size plus Fast DDS's own bookkeeping (about 25 KB at 4 MB).
  EXPECT_EQ(std::count_if(sizes.begin(), sizes.end(),
                          [&](uintmax_t s) { return s >= want && s < want + 64u * 1024u; }),
            1)
      << sizes.size() << " new segment(s)";
}

TEST(Service, SecondLearnerOnTheDomainRefusesToStart) {
  // Two jobs on one domain would take each other's actors and can deadlock at 0 updates/s;
  // the second learner hears the first's status and refuses with the fix in its message.
  const DdqConfig cfg = SmallConfig(121, 1000000);
  const std::string dir_a = TempDir("service_first"), dir_b = TempDir("service_second");
  auto first = std::make_unique<ServiceLearner>(cfg, dir_a);
  std::atomic<bool> stop_first{false};
  std::atomic<int> statuses{0};
  std::thread first_thread(
      [&] { first->Run(&stop_first, [&](const wire::LearnerStatus&) { ++statuses; }); });
  ASSERT_TRUE(WaitFor([&] { return statuses.load() > 2; }, 10.0));
  std::string error;
  {
    ServiceLearner second(cfg, dir_b);  // holds dir_b's lock until the end of this block
    try {
      second.Run(nullptr);
    } catch (const std::runtime_error& e) {
      error = e.what();
    }
  }
  stop_first = true;
  first_thread.join();
  first.reset();
  EXPECT_NE(error.find("another ddq learner is already running on DDS domain 121"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("dds.domain"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(dir_b + "/config.yaml"));  // it wrote nothing
  // With the first one gone, a learner starts (and stops at once on its stop flag). A second
  // learner on its folder at the same time is refused: one run per folder.
  ServiceLearner third(cfg, dir_b);
  EXPECT_THROW(ServiceLearner(cfg, dir_b), SnapshotError);
  std::atomic<bool> stop_now{true};
  EXPECT_NO_THROW(third.Run(&stop_now));
  fs::remove_all(dir_a);
  fs::remove_all(dir_b);
}

// What a start does with an earlier run's checkpoints in the folder: a new run refuses, naming
// the newest file and both ways on; --fresh deletes them; --resume takes the newest good one, and
// is an error when none is usable (it must not silently start over where they are).
TEST(Service, AStartRefusesDeletesOrResumesAnEarlierRunsCheckpoints) {
  const DdqConfig cfg = SmallConfig(128, 10);
  const std::string dir = TempDir("service_begin");
  const std::string ckpts = dir + "/checkpoints";
  std::vector<std::string> log;
  const auto hear = [&](const std::string& m) { log.push_back(m); };
  {
    ServiceLearner empty(cfg, dir);
    EXPECT_FALSE(empty.Begin(LearnerStart::kNew, hear)) << "nothing there: a new run starts";
    EXPECT_FALSE(empty.Begin(LearnerStart::kResume, hear));
    ASSERT_FALSE(log.empty());
    EXPECT_NE(log.back().find("starting fresh"), std::string::npos) << log.back();
  }
  fs::create_directories(ckpts);
  std::ofstream(ckpts + "/ckpt-000000040.ddq") << "not a checkpoint";
  {
    ServiceLearner l(cfg, dir);
    try {
      l.Begin(LearnerStart::kNew, hear);
      ADD_FAILURE() << "a new run beside an earlier run's checkpoints started";
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("ckpt-000000040.ddq"), std::string::npos) << what;
      EXPECT_NE(what.find("--resume"), std::string::npos) << what;
      EXPECT_NE(what.find("--fresh"), std::string::npos) << what;
    }
    EXPECT_TRUE(fs::exists(ckpts + "/ckpt-000000040.ddq")) << "a refusal deletes nothing";
    EXPECT_THROW(l.Begin(LearnerStart::kResume, hear), SnapshotError) << "none usable";
    EXPECT_FALSE(l.Begin(LearnerStart::kFresh, hear));
    EXPECT_FALSE(fs::exists(ckpts));
  }
  fs::remove_all(dir);
}

TEST(Service, ActorMetricsPortsStepByIdAndStopAtTheLastPort) {
  ServiceDef sv;
  sv.actor_metrics_port = 9500;
  sv.actor_metrics_port_stride = 10;
  EXPECT_EQ(ActorMetricsPort(sv, 0), 9500);
  EXPECT_EQ(ActorMetricsPort(sv, 3), 9530);
  try {
    ActorMetricsPort(sv, 6000);
    ADD_FAILURE() << "port 69500 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("service.actor_metrics_port_stride"), std::string::npos);
  }
  sv.actor_metrics_port = 0;  // any free port, whatever the id
  EXPECT_EQ(ActorMetricsPort(sv, 6000), 0);
  ActorCounters k;
  k.steps = 1234, k.policy_version = 7;
  const std::string page = ActorMetricsPage(k, 50.0);
  EXPECT_NE(page.find("ddq_actor_steps_total 1234"), std::string::npos) << page;
  EXPECT_NE(page.find("ddq_actor_policy_version 7"), std::string::npos) << page;
  EXPECT_NE(page.find("ddq_actor_steps_per_second 50"), std::string::npos) << page;
}

// An actor that has not yet heard a learner serves its metrics page (all at zero), so a
// scraper sees it up and waiting, however long the wait (a handshake under load) takes.
TEST(Service, AnActorWaitingForItsFirstWeightsServesItsPage) {
  DdqConfig cfg = SmallConfig(129, 10);
  cfg.service.weights_wait_seconds = 0;  // for ever: the test stops it
  cfg.service.metrics_host = "127.0.0.1";
  cfg.service.actor_metrics_port = 0;
  const std::string dir = TempDir("service_actor_page");
  fs::create_directories(dir);
  const std::string endpoints = dir + "/endpoints.json";
  std::atomic<bool> stop{false};
  std::thread actor([&] { RunActorNode(cfg, {0, 1, 0, endpoints}, &stop); });
  // The endpoints file names the page's port.
  int port = 0;
  EXPECT_TRUE(WaitFor(
      [&] {
        std::ifstream in(endpoints);
        const std::string text((std::istreambuf_iterator<char>(in)), {});
        const size_t at = text.find("127.0.0.1:");
        if (at != std::string::npos) port = std::atoi(text.c_str() + at + 10);
        return port > 0;
      },
      10));
  std::string page;
  if (port > 0) {
    httplib::Client http("127.0.0.1", port);
    EXPECT_TRUE(WaitFor(
        [&] {
          const auto r = http.Get("/metrics");
          if (r && r->status == 200) page = r->body;
          return page.find("# TYPE") != std::string::npos;
        },
        5));
  }
  stop = true;
  actor.join();
  EXPECT_NE(page.find("ddq_actor_steps_total 0"), std::string::npos) << page;
  EXPECT_NE(page.find("ddq_actor_weights_received_total 0"), std::string::npos) << page;
}

// Each batch carries an episode's static rectangles once, and every transition points at the
// rectangles of the episode it was played in: replaying the batches' actions through an arena
// set built like the actor's reproduces every observation, reward and layout.
TEST(Service, ActorBatchesCarryEachEpisodesLayoutOnce) {
  const DdqConfig cfg = SmallConfig(123, 1000000);
  const int m = cfg.run.arenas, n = m * kNumRobots;
  const int per_layout = (kNumBoxes + kMaxObstacles) * kRectFloats;
  dds::Participant learner_side(cfg.dds, "fake-learner");
  dds::Reader<wire::TransitionBatch, wire::TransitionBatchPubSubType> tr(
      learner_side, dds::kTransitionsTopic, dds::Channel::kTransitions, 256);
  dds::Writer<wire::Weights, wire::WeightsPubSubType> ww(learner_side, dds::kWeightsTopic,
                                                         dds::Channel::kWeights);
  DdsActor actor(cfg, 0, 1);
  ASSERT_TRUE(WaitFor([&] { return tr.matched() > 0; }, 30));  // no batch goes unheard
  Rng init(7);
  nn::Mlp net(QLayerSizes(cfg.learner, cfg.arena.NumActions()), init);
  wire::Weights w;
  WeightsFromMlp(net, 1, 0, &w);
  ASSERT_TRUE(ww.Write(w));
  // 2.3 episodes per arena: every arena resets twice, some inside a batch.
  const uint64_t steps = uint64_t(cfg.arena.episode_steps) * 7 / 3;
  actor.Run(nullptr, steps);
  ASSERT_EQ(actor.counters().batches_dropped, 0u);

  std::vector<wire::TransitionBatch> batches;
  wire::TransitionBatch b;
  const uint64_t sent = actor.counters().batches_sent;
  WaitFor(
      [&] {
        while (tr.Take(&b)) batches.push_back(b);
        return batches.size() >= sent;
      },
      10.0);
  ASSERT_EQ(batches.size(), sent);
  VecArena replay(cfg.arena, m, ActorArenaSeed(cfg, 0));
  VecStep out;
  uint64_t replayed = 0;
  size_t layouts_sent = 0, resets_inside_batches = 0;
  for (size_t bi = 0; bi < batches.size(); ++bi) {
    const wire::TransitionBatch& batch = batches[bi];
    ASSERT_EQ(CheckTransitionBatch(batch, cfg.arena.NumActions()), "") << "batch " << bi;
    ASSERT_EQ(batch.batch_seq(), bi);
    ASSERT_EQ(batch.count() % uint32_t(n), 0u);
    const size_t layouts = batch.rects().size() / size_t(per_layout);
    layouts_sent += layouts;
    std::vector<int> arena_of(layouts, -1);
    const int batch_steps = int(batch.count()) / n;
    for (int t = 0; t < batch_steps; ++t, ++replayed) {
      for (int j = 0; j < n; ++j) {
        const size_t k = size_t(t * n + j);
        const int i = j / kNumRobots;
        for (int d = 0; d < kObsDim; ++d)
          ASSERT_EQ(batch.obs()[k * kObsDim + size_t(d)],
                    replay.observations()[size_t(j * kObsDim + d)])
              << "batch " << bi << " step " << t << " robot " << j;
        const uint16_t l = batch.layout()[k];
        ASSERT_LT(l, layouts);
        // One entry per episode: it belongs to a single arena.
        if (arena_of[l] < 0) arena_of[l] = i;
        ASSERT_EQ(arena_of[l], i) << "layout entry " << l << " of batch " << bi;
        const auto want = StaticRects(replay.arena(i).layout());
        for (int r = 0; r < kNumBoxes + kMaxObstacles; ++r) {
          const Obb got =
              RectAt(batch.rects(), size_t(l) * size_t(kNumBoxes + kMaxObstacles) + size_t(r));
          ASSERT_EQ(got.center.x, want[size_t(r)].center.x);
          ASSERT_EQ(got.center.y, want[size_t(r)].center.y);
          ASSERT_EQ(got.half.x, want[size_t(r)].half.x);
          ASSERT_EQ(got.angle, want[size_t(r)].angle);
        }
      }
      replay.Step(batch.action().data() + size_t(t * n), &out);
      for (int j = 0; j < n; ++j)
        ASSERT_EQ(batch.reward()[size_t(t * n + j)], out.reward[size_t(j)]);
      for (int i = 0; i < m; ++i)
        if (out.done[size_t(i)] && t + 1 < batch_steps) ++resets_inside_batches;
    }
    for (size_t l = 0; l < layouts; ++l) EXPECT_GE(arena_of[l], 0) << "unused layout entry " << l;
  }
  EXPECT_EQ(replayed, steps);
  // m entries a batch, plus one for each episode that started inside one: not one a step.
  EXPECT_EQ(layouts_sent, size_t(m) * batches.size() + resets_inside_batches);
  EXPECT_GT(resets_inside_batches, 0u);
}

TEST(Service, ActorEpsilonSpreadsApeXStyle) {
  DdqConfig cfg = LoadConfig(
      "", {"service.epsilon=apex", "service.epsilon_base=0.4", "service.epsilon_alpha=7"});
  EXPECT_DOUBLE_EQ(ActorEpsilon(cfg, 0, 8, 0), 0.4);
  EXPECT_NEAR(ActorEpsilon(cfg, 7, 8, 0), std::pow(0.4, 8.0), 1e-12);
  EXPECT_GT(ActorEpsilon(cfg, 3, 8, 0), ActorEpsilon(cfg, 4, 8, 0));
  cfg = LoadConfig("", {"service.epsilon_alpha=1"});  // linear: the learner's schedule
  EXPECT_DOUBLE_EQ(ActorEpsilon(cfg, 0, 2, 0), 1.0);
  EXPECT_NEAR(ActorEpsilon(cfg, 0, 2, 2000), 1.0 + (0.05 - 1.0) * 0.5, 1e-12);
  EXPECT_NEAR(ActorEpsilon(cfg, 1, 2, 2000), std::pow(1.0 + (0.05 - 1.0) * 0.5, 2.0), 1e-12);
  EXPECT_NEAR(ActorEpsilon(cfg, 0, 1, 1000000), 0.05, 1e-12);
}

// A learner and an actor, each on a thread of its own, with the newest status and counters kept
// for the test; both are stopped and joined (the actor first) whatever fails.
class Running {
 public:
  Running(ServiceLearner& learner, DdsActor& actor) {
    learner_ = std::thread([&] {
      learner.Run(&stop_learner_, [this](const wire::LearnerStatus& s) {
        std::lock_guard<std::mutex> lock(mu_);
        status_ = s;
      });
    });
    actor_ = std::thread([&] {
      actor.Run(&stop_actor_, 0, [this](const ActorCounters& k) {
        std::lock_guard<std::mutex> lock(mu_);
        counters_ = k;
      });
    });
  }
  ~Running() {
    StopActor();
    StopLearner();
  }
  void StopActor() {
    stop_actor_ = true;
    if (actor_.joinable()) actor_.join();
  }
  void StopLearner() {
    stop_learner_ = true;
    if (learner_.joinable()) learner_.join();
  }
  ActorCounters actor_counters() {
    std::lock_guard<std::mutex> lock(mu_);
    return counters_;
  }
  wire::LearnerStatus learner_status() {
    std::lock_guard<std::mutex> lock(mu_);
    return status_;
  }

 private:
  std::atomic<bool> stop_learner_{false}, stop_actor_{false};
  std::mutex mu_;
  wire::LearnerStatus status_;
  ActorCounters counters_;
  std::thread learner_, actor_;
};

// A participant of no run with a writer on each training topic.
struct Rogue {
  explicit Rogue(const DdqConfig& cfg) : p(cfg.dds, "rogue") {}
  dds::Participant p;
  dds::Writer<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions{
      p, dds::kTransitionsTopic, dds::Channel::kTransitions, 16};
  dds::Writer<wire::Weights, wire::WeightsPubSubType> weights{p, dds::kWeightsTopic,
                                                              dds::Channel::kWeights};
  dds::Writer<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes{p, dds::kEpisodesTopic,
                                                                         dds::Channel::kEvents, 16};
  dds::Writer<wire::LearnerStatus, wire::LearnerStatusPubSubType> status{p, dds::kStatusTopic,
                                                                         dds::Channel::kStatus};
};

// Garbage on every topic: the learner and the actor drop and count it, and keep working.
TEST(Service, RoguePublisherIsDroppedAndCounted) {
  DdqConfig cfg = SmallConfig(122, 1000000);
  // Take every batch off the wire at once: the rogue's must not queue behind the real actor's
  // while a slow (sanitizer) learner works through the samples-per-insert budget.
  cfg.service.samples_per_insert = 0.5;
  const std::string dir = TempDir("service_rogue");
  ServiceLearner learner(cfg, dir);
  DdsActor actor(cfg, 0, 1);
  Running running(learner, actor);
  auto actor_counters = [&] { return running.actor_counters(); };
  auto learner_status = [&] { return running.learner_status(); };
  ASSERT_TRUE(WaitFor([&] { return actor_counters().weights_received > 0; }, 20));

  Rogue rogue(cfg);
  auto& tw = rogue.transitions;
  auto& ww = rogue.weights;
  auto& ew = rogue.episodes;
  auto& sw = rogue.status;
  ASSERT_TRUE(
      WaitFor([&] { return tw.matched() > 0 && ww.matched() > 0 && ew.matched() > 0; }, 30));

  // Five malformed transition batches, each wrong in another way. They carry the run's id, so
  // that validation (not the run check) is what refuses them.
  ASSERT_TRUE(WaitFor([&] { return learner_status().run_id().size() > 0; }, 20));
  const std::string run = learner_status().run_id().to_string();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int k = 0; k < 5; ++k) {
    wire::TransitionBatch b;
    b.run_id(run);
    b.actor_id(900);
    b.batch_seq(uint64_t(k));
    b.count(2);
    b.obs().assign(2 * kObsDim, k == 0 ? nan : 0.1f);
    b.next_obs().assign(k == 1 ? 7 : 2 * kObsDim, 0.1f);
    b.action() = {k == 2 ? 9999 : 1, 2};
    b.reward() = {0, 0};
    b.terminal() = {0, uint8_t(k == 3 ? 7 : 0)};
    b.layout() = {0, 0};
    b.rects().assign(k == 4 ? 3 : size_t(kNumBoxes + kMaxObstacles) * kRectFloats, 0.2f);
    ASSERT_TRUE(tw.Write(b));
  }
  // Three implausible episodes.
  for (int k = 0; k < 3; ++k) {
    wire::EpisodeStats e;
    e.run_id(run);
    e.actor_id(900);
    e.total_reward(k == 0 ? nan : -10.0f);
    e.epsilon(k == 1 ? 3.0f : 0.1f);
    e.agent_collisions(k == 2 ? 4000000000u : 0u);
    ASSERT_TRUE(ew.Write(e));
  }
  // A status with an unknown state must not make the actor stop.
  wire::LearnerStatus bogus;
  bogus.state(wire::LearnerState(9));
  ASSERT_TRUE(sw.Write(bogus));

  ASSERT_TRUE(WaitFor([&] { return learner_status().batches_invalid() >= 5; }, 30));
  // The learner is still training on the real actor's data.
  const uint64_t updates = learner_status().q_updates();
  EXPECT_TRUE(WaitFor([&] { return learner_status().q_updates() > updates + 50; }, 30));
  // The learner stops publishing, so nothing of its own can overtake the rogue's weights.
  running.StopLearner();
  const uint64_t version_before = actor_counters().policy_version;
  // Weights with a bad checksum, with the wrong shape, and with a NaN (checksum made to match).
  Rng rng(1);
  nn::Mlp net(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  const uint64_t future = std::numeric_limits<uint64_t>::max() - 10;
  for (int k = 0; k < 3; ++k) {
    const uint64_t rejected_before = actor_counters().weights_rejected;
    wire::Weights w;
    WeightsFromMlp(net, future + uint64_t(k), 1, &w);
    if (k == 0) w.params()[3] += 1;
    if (k == 1) {
      w.layer_sizes() = {30, 8, 17};
      w.checksum(WeightsChecksum(w));
    }
    if (k == 2) {
      w.params()[0] = nan;
      w.checksum(WeightsChecksum(w));
    }
    ASSERT_TRUE(ww.Write(w));
    EXPECT_TRUE(WaitFor([&] { return actor_counters().weights_rejected > rejected_before; }, 10))
        << "weights sample " << k << " was not refused";
  }
  // The actor still acts on the learner's weights, not the rogue's.
  EXPECT_EQ(actor_counters().policy_version, version_before);
  running.StopActor();

  const wire::LearnerStatus s = learner.last_status();
  EXPECT_EQ(s.batches_invalid(), 5u);
  EXPECT_GE(s.batches_received(), 5u);
  // Only the real actor's episodes were counted.
  for (const EpisodeRecord& r : learner.history()) EXPECT_TRUE(std::isfinite(r.total_reward));
  EXPECT_LE(learner.history().size(), actor.counters().episodes);
  EXPECT_GT(learner.history().size(), 0u);
  EXPECT_EQ(actor.counters().weights_rejected, 3u);
  EXPECT_LT(actor.counters().policy_version, future);
  EXPECT_FALSE(actor.counters().learner_finished);
  fs::remove_all(dir);
}

// Whom each side listens to: samples of another run, of another learner of this
// run, weights stamped far in the future, actor ids over service.actors, and a second process
// with a live actor's id. None of it changes what the actor plays with or when it stops, and
// none of it is counted as the run's experience; each is counted where an operator sees it.
TEST(Service, OtherRunsOtherLearnersAndImpostorsAreIgnored) {
  DdqConfig cfg = SmallConfig(124, 1000000);
  cfg.service.actors = 2;
  cfg.service.samples_per_insert = 0.5;
  const std::string dir = TempDir("service_pinned");
  ServiceLearner learner(cfg, dir);
  DdsActor actor(cfg, 0, 2);
  Running running(learner, actor);
  ASSERT_TRUE(WaitFor([&] { return running.actor_counters().weights_received > 0; }, 20));
  ASSERT_TRUE(WaitFor([&] { return running.learner_status().episodes() > 0; }, 60));
  const wire::LearnerStatus real = running.learner_status();
  const std::string run = real.run_id().to_string();

  Rogue rogue(cfg);
  auto& tw = rogue.transitions;
  auto& ww = rogue.weights;
  auto& ew = rogue.episodes;
  auto& sw = rogue.status;
  ASSERT_TRUE(WaitFor(
      [&] { return tw.matched() > 0 && ww.matched() > 0 && ew.matched() > 0 && sw.matched() > 0; },
      30));

  // Experience: a well-formed batch and episode of another run, and an episode of this run
  // from actor id 5 (the run has 2).
  const wire::TransitionBatch b = testing::TwoTransitions("someone-elses-run", 1);
  ASSERT_EQ(CheckTransitionBatch(b, cfg.arena.NumActions()), "");
  ASSERT_TRUE(tw.Write(b));
  wire::EpisodeStats e;
  e.run_id("someone-elses-run");
  e.actor_id(1);
  ASSERT_TRUE(ew.Write(e));
  e.run_id(run);
  e.actor_id(5);
  ASSERT_TRUE(ew.Write(e));
  EXPECT_TRUE(WaitFor(
      [&] {
        const wire::LearnerStatus s = running.learner_status();
        return s.batches_foreign() >= 1 && s.episodes_foreign() >= 2;
      },
      30));

  // The learner's side: a finished status of another run, and one of this run from another
  // learner; newer weights from another learner of this run; and weights that claim to be this
  // learner's but are stamped a day ahead.
  Rng rng(3);
  nn::Mlp net(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  const uint64_t foreign_before = running.actor_counters().samples_foreign;
  const uint64_t rejected_before = running.actor_counters().weights_rejected;
  // One at a time, each waited for: the status and weights channels keep only the newest
  // sample, so two written back to back may arrive as one (seen under ThreadSanitizer).
  const auto heard = [&](uint64_t foreign, uint64_t rejected) {
    return WaitFor(
        [&] {
          const ActorCounters k = running.actor_counters();
          return k.samples_foreign >= foreign_before + foreign &&
                 k.weights_rejected >= rejected_before + rejected;
        },
        30);
  };
  const auto counts = [&] {
    return std::to_string(running.actor_counters().samples_foreign - foreign_before) +
           " foreign, " +
           std::to_string(running.actor_counters().weights_rejected - rejected_before) +
           " rejected";
  };
  wire::LearnerStatus finished;
  finished.state(wire::LEARNER_FINISHED);
  finished.run_id("someone-elses-run");
  finished.learner_id(real.learner_id());
  ASSERT_TRUE(sw.Write(finished));
  EXPECT_TRUE(heard(1, 0)) << counts();
  finished.run_id(run);
  finished.learner_id(real.learner_id() + 1);
  ASSERT_TRUE(sw.Write(finished));
  EXPECT_TRUE(heard(2, 0)) << counts();
  wire::Weights w;
  WeightsFromMlp(net, (WallMillis() + 60000) << 20, 1, &w);
  w.run_id(run);
  w.learner_id(real.learner_id() + 1);
  ASSERT_TRUE(ww.Write(w));
  EXPECT_TRUE(heard(3, 0)) << counts();
  WeightsFromMlp(net, (WallMillis() + 86400000) << 20, 1, &w);
  w.run_id(run);
  w.learner_id(real.learner_id());
  ASSERT_TRUE(ww.Write(w));
  EXPECT_TRUE(heard(3, 1)) << counts();

  // A second process that calls itself actor 0.
  DdsActor twin(cfg, 0, 2);
  std::atomic<bool> stop_twin{false};
  std::thread twin_thread([&] { twin.Run(&stop_twin); });
  const bool duplicate =
      WaitFor([&] { return running.learner_status().actors_duplicate() == 1; }, 60);
  stop_twin = true;
  twin_thread.join();
  EXPECT_TRUE(duplicate);

  // The actor still plays the real learner's weights, and has not heard of a finish.
  const ActorCounters k = running.actor_counters();
  EXPECT_FALSE(k.learner_finished);
  EXPECT_LT(k.policy_version >> 20, WallMillis() + 1000);
  running.StopActor();
  running.StopLearner();
  const wire::LearnerStatus s = learner.last_status();
  // Compared with the learner's final version: the last status seen while it ran can lag the
  // weights the actor already has.
  EXPECT_LE(k.policy_version, s.policy_version());
  EXPECT_EQ(s.batches_invalid(), 0u);
  EXPECT_EQ(s.batches_foreign(), 1u);
  EXPECT_EQ(s.episodes_foreign(), 2u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ddq
