#include "learner/service/service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <thread>

#include "core/base/parallel.h"
#include "core/dds/dds.h"
#include "core/dds/roles_dds.h"
#include "core/dds/wire_check.h"
#include "core/io/files.h"
#include "core/io/snapshot_io.h"
#include "core/metrics/metrics.h"
#include "core/report/curves.h"
#include "learner/checkpoint_dir.h"
#include "learner/learner.h"
#include "learner/service/flow_control.h"
#include "learner/service/snapshot_publisher.h"
#include "learner/service/status_report.h"
#include "learner/trainer.h"
#include "trainingPubSubTypes.h"

namespace ddq {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr size_t kVersionsKept = 4096;  // published versions remembered for the lag measure

// "20261217-134836-3f9a1c": when the run began (UTC) and 24 random bits.
std::string NewRunId() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char when[32];
  std::strftime(when, sizeof(when), "%Y%m%d-%H%M%S", &tm);
  return fmt::format("{}-{:06x}", when, std::random_device{}() & 0xffffff);
}

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Member r's folder in a group's run folder: member 0's is the run folder itself.
std::string MemberDir(const std::string& root, LearnerGroup* group) {
  return !group || group->rank() == 0 ? root : root + "/member-" + std::to_string(group->rank());
}

// The old group's member folders in `root` that hold checkpoints, member by member (0 first).
std::vector<std::string> OldMemberDirs(const std::string& root) {
  std::vector<std::string> dirs = {root};
  for (int m = 1;; ++m) {
    const std::string d = root + "/member-" + std::to_string(m);
    if (!fs::exists(d + "/checkpoints")) break;
    dirs.push_back(d);
  }
  return dirs;
}

// 63 bits of FNV-1a over the bytes of `v`.
int64_t Hash63(const std::vector<float>& v) {
  uint64_t h = 1469598103934665603ull;
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  for (size_t k = 0; k < v.size() * sizeof(float); ++k) h = (h ^ p[k]) * 1099511628211ull;
  return int64_t(h >> 1);
}

}  // namespace

struct ServiceLearner::Impl {
  Impl(const DdqConfig& c, std::string out, LearnerGroup* g)
      : cfg(CheckpointableConfig(c)),
        group(g && g->size() > 1 ? g : nullptr),
        member(group ? group->rank() : 0),
        root(out),
        out_dir(MemberDir(out, group)),
        lock((fs::create_directories(out_dir), out_dir)),
        learner(cfg, true,
                member == 0 ? SnapshotFiles{out_dir + "/best.ddq", out_dir + "/snapshots"}
                            : SnapshotFiles{}),
        participant(c.dds, member == 0 ? "ddq-learner" : "ddq-learner-" + std::to_string(member)),
        experience(participant, c.arena.NumActions(), c.service.history_depth, c.service.actors,
                   member, /*episodes=*/member == 0),
        weights_out(participant, learner_id),
        status_out(participant, dds::kStatusTopic, dds::Channel::kStatus),
        flow(c),
        checkpoints(out_dir + "/checkpoints", c.train.checkpoint_keep) {
    learner.set_run_id(cfg.service.run_id.empty() ? NewRunId() : cfg.service.run_id);
    if (group) learner.agent().set_group(group);  // member 0's networks to every member
  }

  bool leader() const { return member == 0; }

  // Two learners on one domain take each other's actors: each drops the other's batches as
  // stale, and an actor holding the newer learner's weights ignores the older one's, so a job
  // can sit at 0 updates/s. A live learner publishes its status every status_seconds; hearing
  // one before this learner has written anything means another job owns the domain.
  void RefuseIfAnotherLearner() {
    const double probe = cfg.service.learner_probe_seconds;
    if (probe <= 0) return;
    dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> others(
        participant, dds::kStatusTopic, dds::Channel::kStatus);
    const auto t0 = Clock::now();
    wire::LearnerStatus s;
    while (Seconds(t0, Clock::now()) < probe) {
      // The reader matches this learner's own status writer too. Discovery on shared memory
      // and loopback takes well under 0.5 s (0.01-0.22 s measured with both cores busy); with
      // no other writer by then, nobody else is there. A missed one is the old behaviour, never
      // a false refusal.
      if (Seconds(t0, Clock::now()) > 0.5 && others.matched() <= 1) return;
      if (!others.Wait(0.05)) continue;
      while (others.Take(&s)) {
        if (!CheckLearnerStatus(s).empty()) continue;
        throw std::runtime_error(
            "another ddq learner is already running on DDS domain " +
            std::to_string(cfg.dds.domain) + " (at episode " + std::to_string(s.episodes()) +
            ", policy version " + std::to_string(s.policy_version()) +
            "); stop it, or give this job its own domain with --set dds.domain=N");
      }
    }
  }

  // In a group a collective: member 0 publishes, and every member learns the version (for the
  // staleness of its own actors' batches).
  void Publish() {
    const uint64_t updates = learner.agent().q().updates();
    uint64_t version = 0;
    if (leader()) {
      version = learner.NextVersion();
      weights_out.Publish(learner.weights(), version, updates);
    }
    if (group) {
      std::vector<int64_t> v = {int64_t(version)};
      group->Max(v);
      version = uint64_t(v[0]);
    }
    published[version] = updates;
    while (published.size() > kVersionsKept) published.erase(published.begin());
  }

  // A batch the experience source has validated: sequence, staleness, then the replay.
  void Ingest(const ExperienceBatch& b) {
    // Sequence gaps: batches an actor sent that never arrived. A restarted actor starts at 0.
    auto [it, fresh] = next_sequence.try_emplace(b.actor_id, 0);
    if (!fresh && b.sequence > it->second) batches_lost += b.sequence - it->second;
    it->second = b.sequence + 1;
    const uint64_t updates = learner.agent().q().updates();
    const auto v = published.find(b.policy_version);
    if (v == published.end() || updates - v->second > uint64_t(cfg.service.max_policy_lag)) {
      ++batches_stale;
      return;
    }
    const uint64_t lag = updates - v->second;
    lag_sum += double(lag);
    ++lag_count;
    lag_max = std::max(lag_max, lag);
    learner.Ingest(b);
    flow.Inserted(b.count());
  }

  bool DrainEpisodes() {
    bool any = false;
    EpisodeReport e;
    while (experience.TakeEpisode(&e)) {
      any = true;
      actors.insert(e.actor_id);
      // At the episode an evaluation falls due, not after the rest of what has arrived.
      if (learner.TakeEpisode(e.stats) && learner.EvalDue()) {
        RunEval();
        // A first checkpoint at the first eval point, not service.checkpoint_seconds in: a
        // learner that dies in its first minute is restarted from it, not from nothing.
        if (!checkpoint_written && cfg.service.checkpoint_seconds > 0) {
          if (group)
            checkpoint_pending = true;  // every member's, at the next turn's agreement
          else
            TryCheckpoint();
        }
      }
    }
    return any;
  }

  void RunEval() {
    std::vector<std::string> written;  // snapshots/episode-N.ddq first, then best.ddq
    try {
      learner.Evaluate(&written);
    } catch (const SnapshotError& e) {
      // A full or failing disk: the eval point is measured and kept (curve, status), its
      // snapshot file is not, and training goes on.
      ++write_failures;
      spdlog::warn("learner: {}; the eval point's snapshot is not kept, training goes on",
                   e.what());
      written.clear();
    }
    const EvalPoint& p = learner.evals().back();
    const EvalMetrics& m = p.metrics;
    spdlog::info(
        "learner: eval at episode {}: achievement {:.2f}, collisions {:.2f}/{:.2f}, reward "
        "{:.1f}",
        p.episode, m.achievement_rate, m.agent_collisions, m.object_collisions, m.mean_reward);
    if (publisher && !written.empty()) publisher->Publish(written.front());
    DrawCurve();
  }

  // <out>/curve.png, redrawn at each evaluation and at the end; a picture that cannot be drawn
  // does not stop training.
  void DrawCurve() const {
    try {
      WriteTrainingCurvePng(learner.history(), learner.evals(), cfg.train.moving_average,
                            out_dir + "/curve.png");
    } catch (const std::exception& e) {
      spdlog::warn("learner: {}", e.what());
    }
  }

  LearnerGauges Gauges() const {
    LearnerGauges g;
    const DynaQAgent& agent = learner.agent();
    g.replay_size = agent.replay().size();
    g.replay_capacity = uint64_t(cfg.learner.replay_capacity);
    g.checkpoint_age_seconds =
        checkpoint_written ? Seconds(*checkpoint_written, Clock::now()) : -1.0;
    g.reward_model_loss = agent.stats().model_loss.reward_mse;
    g.plan_loss = agent.stats().plan_loss;
    g.write_failures = write_failures;
    return g;
  }

  // The metrics page, at every status; a progress row every train.progress_seconds and at the
  // end.
  void Report(const wire::LearnerStatus& st, bool final_row) {
    const LearnerGauges g = Gauges();
    if (metrics_server) metrics_server->server().Set(LearnerMetricsPage(st, g));
    if (!progress_files) return;
    const auto now = Clock::now();
    if (final_row || !progress_row || Seconds(*progress_row, now) >= cfg.train.progress_seconds) {
      progress_row = now;
      progress_files->Write(st, g);
    }
  }

  const EvalMetrics* LastEval() const {
    return learner.evals().empty() ? nullptr : &learner.evals().back().metrics;
  }

  // A periodic checkpoint that cannot be written (a full disk) is tried again at the next
  // one; the newest good checkpoint stays where it was.
  void TryCheckpoint() {
    try {
      SaveCheckpoint();
    } catch (const SnapshotError& e) {
      ++write_failures;
      spdlog::warn("learner: {}; a checkpoint is tried again in {:.0f} s, training goes on",
                   e.what(), cfg.service.checkpoint_seconds);
    }
  }

  void SaveCheckpoint() {
    pb::Checkpoint c;
    learner.SaveTo(&c);
    c.set_env_steps(flow.inserted() / kNumRobots);
    c.set_learn_calls(flow.learn_calls());
    c.set_group_size(uint32_t(group ? group->size() : 1));
    checkpoints.Save(c, learner.episodes());
    checkpoint_written = Clock::now();
  }

  void Restore(const pb::Checkpoint& c) {
    if (c.arena_episodes_size() != 0)
      throw SnapshotError("checkpoint",
                          "is a synchronous trainer's (ddq train-sync / study), not a learner's");
    const std::string& was = c.snapshot().run_id();
    if (!cfg.service.run_id.empty() && !was.empty() && was != cfg.service.run_id)
      throw ConfigError("the checkpoints in " + out_dir + "/checkpoints are of run '" + was +
                        "', but service.run_id is '" + cfg.service.run_id +
                        "': resume without service.run_id, or give the new run its own --out");
    learner.RestoreFrom(c);  // the run id too
    flow.Restore(c.transitions_inserted(), c.learn_calls());
  }

  // <out>/run.json: the run and learner that actors (and `ddq train`) follow, once this learner
  // owns the domain.
  void WriteRunFile() const {
    nlohmann::json j = {{"run_id", learner.run_id()},
                        {"learner_id", fmt::format("{:016x}", learner_id)},
                        {"pid", getpid()},
                        {"domain", cfg.dds.domain}};
    if (group) {
      j["group_size"] = group->size();
      j["group_parent_pid"] = getppid();  // the mpirun that started the group, on this host
    }
    WriteFileAtomic(out_dir + "/run.json", {j.dump() + "\n"});
  }

  wire::LearnerStatus MakeStatus(wire::LearnerState state) {
    const auto now = Clock::now();
    const double dt = std::max(1e-9, Seconds(last_status_time, now));
    const DynaQAgent& agent = learner.agent();
    const uint64_t episodes = learner.episodes();
    wire::LearnerStatus s;
    s.run_id(learner.run_id());
    s.learner_id(learner_id);
    s.status_seq(status_sequence++);
    s.state(state);
    s.policy_version(learner.version());
    s.episodes(episodes);
    s.episode_budget(uint64_t(cfg.train.episodes));
    s.transitions_inserted(flow.inserted());
    s.batches_received(experience.batches_received());
    s.batches_invalid(experience.batches_invalid());
    s.batches_stale(batches_stale);
    s.batches_lost(batches_lost);
    s.batches_foreign(experience.batches_foreign());
    s.episodes_foreign(experience.episodes_foreign());
    s.actors_duplicate(experience.actors_duplicate());
    s.q_updates(agent.q().updates());
    s.planning_updates(agent.planning_updates());
    s.model_updates(agent.model() ? agent.model()->updates() : 0);
    // Rates since the last status; once the run has ended, over the whole run (the statuses
    // that say it ended come 60 ms apart, with no work between them).
    const bool ended = state == wire::LEARNER_FINISHED || state == wire::LEARNER_STOPPING;
    const double span = ended ? std::max(1e-9, learner.wall_seconds()) : dt;
    s.inserts_per_second(double(flow.inserted() - (ended ? 0 : last_status_inserted)) / span);
    s.updates_per_second(double(agent.q().updates() - (ended ? 0 : last_status_updates)) / span);
    s.samples_per_insert(flow.achieved_samples_per_insert());
    s.policy_lag_mean(lag_count ? lag_sum / double(lag_count) : 0.0);
    s.policy_lag_max(lag_max);
    s.q_loss(agent.stats().q_loss);
    s.model_loss(agent.stats().model_loss.transition_nll);
    double mr = 0, ar = 0;
    RecentAverages(learner.history(), cfg.train.moving_average, &mr, &ar);
    s.mean_reward(mr);
    s.achievement_rate(ar);
    if (!learner.evals().empty()) {
      const EvalPoint& e = learner.evals().back();
      s.eval_episode(e.episode);
      for (const EvalMetricField& f : EvalMetricFields())
        s.eval_metrics().push_back(e.metrics.*f.field);
    }
    s.wall_seconds(learner.wall_seconds());
    s.actors_seen(uint32_t(actors.size()));
    s.learn_cpu_seconds(agent.learn_cpu_seconds());
    s.learn_calls(agent.learn_calls());
    s.thread_cpu_seconds(ThisThreadCpuSeconds());
    last_status_time = now;
    last_status_inserted = flow.inserted();
    last_status_updates = agent.q().updates();
    return s;
  }

  // A group's resume, with the same number of members or another. The networks, optimisers,
  // counters and schedule come from the newest checkpoint any old member wrote (the members'
  // networks are the same at a checkpoint the group agreed on; after a member died, the
  // survivors' are the newest); the replay is the old shards of members k with k mod P == this
  // member, each from its member's newest checkpoint, for k below the size of the group that
  // wrote the chosen checkpoint. Member 0 chooses, every member follows.
  bool ResumeGroup(const std::function<void(const std::string&)>& log) {
    SoloGroup alone;
    LearnerGroup& g = group ? *group : alone;
    const std::vector<std::string> dirs = OldMemberDirs(root);
    std::vector<int64_t> chosen = {-1};  // the old member whose checkpoint has the state
    if (leader()) {
      uint64_t best = 0;
      for (size_t k = 0; k < dirs.size(); ++k) {
        pb::Checkpoint c;
        CheckpointDir d(dirs[k] + "/checkpoints", cfg.train.checkpoint_keep);
        if (!d.LoadNewest(log, &c)) continue;
        const uint64_t updates = c.q_updates();
        if (chosen[0] < 0 || updates > best) {
          chosen[0] = int64_t(k);
          best = updates;
        }
      }
    }
    g.Max(chosen);
    if (chosen[0] < 0) return false;
    pb::Checkpoint state;
    CheckpointDir from(dirs[size_t(chosen[0])] + "/checkpoints", cfg.train.checkpoint_keep);
    const auto path = from.LoadNewest(log, &state, [this](const pb::Checkpoint& k) { Restore(k); });
    if (!path)
      throw std::runtime_error("learner group: the checkpoint chosen is gone: " + from.dir());
    // This member's shards, from the members of the group that wrote the chosen checkpoint: a
    // folder beyond it is a larger group's, whose shards were merged into that group's.
    const size_t old_members =
        state.group_size() > 0 ? std::min(dirs.size(), size_t(state.group_size())) : dirs.size();
    if (leader() && old_members < dirs.size())
      log("member-" + std::to_string(old_members) +
          " and beyond are a larger group's folders, whose shards the checkpoint chosen already "
          "holds: left out");
    ReplayBuffer& replay = learner.agent().replay();
    replay.Clear();
    ReplayBuffer shard(cfg.learner.replay_capacity);
    std::string took;
    for (size_t k = size_t(member); k < old_members; k += size_t(g.size())) {
      pb::Checkpoint c;
      CheckpointDir d(dirs[k] + "/checkpoints", cfg.train.checkpoint_keep);
      if (!d.LoadNewest(log, &c) || c.replay().empty()) continue;
      shard.Restore(c.replay());
      replay.AppendFrom(shard);
      took += (took.empty() ? "" : ", ") + std::to_string(k);
    }
    log("member " + std::to_string(member) + " of " + std::to_string(g.size()) + ": resumed from " +
        *path + " at episode " + std::to_string(learner.episodes()) + ", " +
        std::to_string(learner.agent().q().updates()) +
        " Q updates; replay shards of old members " + (took.empty() ? "none" : took) + " (" +
        std::to_string(replay.size()) + " transitions)");
    // Checkpoints record the same networks on every member only when the group agreed on the
    // moment; these are the chosen one's, on every member.
    if (group) {
      learner.agent().SyncNetworks();
      learner.agent().SeparateSamplingStreams();  // the chosen one's streams, on every member
    }
    return true;
  }

  // Run's loop in a group. Each turn: member 0 takes the episodes (and evaluates); every member
  // takes up to 64 of its actors' batches; then one all-reduce agrees on the turn, and all act
  // on the same answer: stop, end, checkpoint, compare networks after an eval point, learn (when
  // every member's flow control allows it). Status is member 0's, on its own clock.
  void RunGroup(const std::function<bool()>& stopping,
                const std::function<void(wire::LearnerState, bool)>& emit) {
    const ServiceDef& sv = cfg.service;
    DynaQAgent& agent = learner.agent();
    ExperienceBatch batch;
    auto last_checkpoint = Clock::now(), last_data = Clock::now(), last_status = Clock::now();
    while (true) {
      bool busy = DrainEpisodes();
      const bool done = learner.done();  // a member > 0's follows member 0's count
      for (int taken = 0; !done && taken < 64 && flow.InsertAllowed(agent.replay().size()) &&
                          experience.TakeBatch(&batch);
           ++taken) {
        Ingest(batch);
        busy = true;
      }
      const auto now = Clock::now();
      if (busy) last_data = now;
      const bool idle =
          leader() && sv.idle_exit_seconds > 0 && Seconds(last_data, now) > sv.idle_exit_seconds;
      const bool checkpoint =
          leader() &&
          (checkpoint_pending ||
           (sv.checkpoint_seconds > 0 && Seconds(last_checkpoint, now) >= sv.checkpoint_seconds));
      // Minima; maxima as minima of the negated.
      std::vector<int64_t> turn = {
          flow.LearnAllowed(agent.replay().size()) ? 1 : 0,
          -int64_t(stopping() || idle),
          -int64_t(leader() && (learner.budget_reached() || learner.stopped_early())),
          -int64_t(leader() && done),
          -int64_t(leader() ? learner.episodes() : 0),
          -int64_t(checkpoint),
          -int64_t(leader() ? learner.evals().size() : 0)};
      group->Min(turn);
      if (!leader()) learner.FollowEpisodes(uint64_t(-turn[4]));
      if (-turn[1]) {
        if (idle) spdlog::warn("learner: no data for {:.0f} s; stopping", sv.idle_exit_seconds);
        return;
      }
      if (-turn[2]) {
        if (leader() && learner.stopped_early())
          spdlog::info(
              "learner: {} evaluations without beating the best on the validation layouts; "
              "stopping early at episode {}",
              cfg.train.early_stop_evals, learner.episodes());
        finished = true;
        return;
      }
      if (size_t(-turn[6]) != evals_checked) {
        evals_checked = size_t(-turn[6]);
        CheckSameNetworks();
      }
      if (-turn[5]) {
        checkpoint_pending = false;
        last_checkpoint = now;
        TryCheckpoint();
      }
      if (!-turn[3] && turn[0] == 1) {
        learner.Learn();
        flow.Learned();
        if (flow.learn_calls() % uint64_t(sv.publish_interval) == 0) Publish();
      } else if (!busy) {
        experience.Wait(0.002);
      }
      if (Seconds(last_status, now) >= sv.status_seconds) {
        last_status = now;
        emit(agent.replay().size() < cfg.learner.learning_starts ? wire::LEARNER_WARMUP
                                                                 : wire::LEARNER_TRAINING,
             false);
      }
    }
  }

  // The members' Q-networks against each other (a collective); throws when they differ.
  void CheckSameNetworks() {
    const int64_t h = Hash63(learner.weights().FlattenParams());
    std::vector<int64_t> v = {h, -h};
    group->Min(v);
    if (v[0] != -v[1])
      throw std::runtime_error(fmt::format(
          "learner group: the members' Q-networks differ at episode {} (hashes from {:x} to {:x}): "
          "a member's update went wrong; the run stops rather than train on",
          learner.episodes(), v[0], -v[1]));
  }

  DdqConfig cfg;
  LearnerGroup* group;  // nullptr alone (or in a group of one)
  int member;           // this member's rank; 0 alone
  std::string root;     // the run folder (member 0's out_dir)
  std::string out_dir;
  DirLock lock;                     // one learner per run folder
  bool checkpoint_pending = false;  // member 0's first-eval checkpoint, for the whole group
  size_t evals_checked = 0;         // eval points whose networks the group has compared
  // Names this learner on the wire: actors follow one learner of their run. A random one per
  // process, unless service.learner_id gives it: ddq train restarts a learner that died with
  // its id, so that the actors it started follow the new one at once.
  uint64_t learner_id = LearnerIdOf(cfg.service) != 0 ? LearnerIdOf(cfg.service) : RandomId64();
  std::unique_ptr<SnapshotPublisher> publisher;           // when a model server was given
  std::unique_ptr<metrics::ListedServer> metrics_server;  // unless service.metrics_host is ""
  std::unique_ptr<ProgressFiles> progress_files;
  std::optional<Clock::time_point> progress_row, checkpoint_written;
  uint64_t write_failures = 0;  // checkpoints and eval snapshots that could not be written
  // The learning, the run's schedule, its checkpoints' content and its snapshots. Its run id
  // names this run in every snapshot it writes; kept across resumes (it is in the checkpoint).
  Learner learner;
  dds::Participant participant;
  DdsExperienceSource experience;
  DdsWeightPublisher weights_out;
  dds::Writer<wire::LearnerStatus, wire::LearnerStatusPubSubType> status_out;

  FlowControl flow;
  CheckpointDir checkpoints;
  std::atomic<bool> stop_requested{false};
  uint64_t batches_stale = 0, batches_lost = 0;
  double lag_sum = 0;
  uint64_t lag_count = 0, lag_max = 0;
  std::map<uint64_t, uint64_t> published;  // version -> Q updates behind it
  std::map<uint32_t, uint64_t> next_sequence;
  std::set<uint32_t> actors;
  bool finished = false;
  Clock::time_point last_status_time = Clock::now();
  uint64_t last_status_inserted = 0, last_status_updates = 0, status_sequence = 0;
  wire::LearnerStatus last_status;
};

ServiceLearner::ServiceLearner(const DdqConfig& cfg, std::string out_dir, LearnerGroup* group)
    : impl_(std::make_unique<Impl>(cfg, std::move(out_dir), group)) {}

ServiceLearner::~ServiceLearner() = default;

void ServiceLearner::PublishTo(const std::string& url, const std::string& token,
                               const std::string& ca_cert_file) {
  Impl& s = *impl_;
  s.publisher = std::make_unique<SnapshotPublisher>(url, token, ca_cert_file);
  // Catch-up: whatever an earlier run of this folder wrote, in order; the server keeps one copy.
  std::vector<std::string> existing;
  std::error_code ec;
  for (const auto& f : fs::directory_iterator(s.out_dir + "/snapshots", ec))
    if (f.path().extension() == ".ddq") existing.push_back(f.path().string());
  std::sort(existing.begin(), existing.end());
  for (const std::string& p : existing) s.publisher->Publish(p);
  spdlog::info(
      "learner: publishing snapshots to the model server at {} ({} already in {}/snapshots)", url,
      existing.size(), s.out_dir);
}

bool ServiceLearner::Resume(const std::function<void(const std::string&)>& log) {
  // A group's checkpoints (member folders beside the run's), whatever the size of this one.
  if (impl_->group || OldMemberDirs(impl_->root).size() > 1) return impl_->ResumeGroup(log);
  pb::Checkpoint c;
  const auto path = impl_->checkpoints.LoadNewest(
      log, &c, [this](const pb::Checkpoint& k) { impl_->Restore(k); });
  if (!path) return false;
  log("resumed from " + *path + " at episode " + std::to_string(impl_->learner.episodes()) + ", " +
      std::to_string(impl_->learner.agent().q().updates()) + " Q updates");
  return true;
}

bool ServiceLearner::Begin(LearnerStart how, const std::function<void(const std::string&)>& log) {
  const std::string dir = impl_->checkpoints.dir();
  if (how == LearnerStart::kResume) {
    if (Resume(log)) return true;
    log("no checkpoint in " + dir + "; starting fresh");
    return false;
  }
  const std::vector<std::string> old = ListCheckpoints(dir);
  if (old.empty()) return false;
  if (how == LearnerStart::kNew)
    throw ConfigError("--out " + impl_->out_dir +
                      " holds an earlier run's checkpoints (newest: " + old.front() +
                      "): continue it with --resume, or start over with --fresh (deletes them)");
  fs::remove_all(dir);
  log("--fresh: deleted the earlier run's checkpoints in " + dir);
  return false;
}

void ServiceLearner::Stop() { impl_->stop_requested = true; }

void ServiceLearner::Run(const std::atomic<bool>* stop,
                         const std::function<void(const wire::LearnerStatus&)>& status) {
  Impl& s = *impl_;
  const ServiceDef& sv = s.cfg.service;
  DynaQAgent& agent = s.learner.agent();
  s.learner.RestartClock();
  s.last_status_time = Clock::now();
  s.last_status_inserted = s.flow.inserted();
  s.last_status_updates = agent.q().updates();
  if (s.leader()) s.RefuseIfAnotherLearner();
  if (s.group) {  // member 0's run id (new, or its checkpoint's) names the group's run
    std::string id = s.learner.run_id();
    s.group->Broadcast(&id);
    s.learner.set_run_id(id);
  }
  s.experience.Pin(s.learner.run_id());
  s.weights_out.Pin(s.learner.run_id());
  fs::create_directories(s.out_dir);
  if (!s.leader()) {
    spdlog::info("learner: member {} of a group of {}, run '{}', its actors on {}", s.member,
                 s.group->size(), s.learner.run_id(), dds::TransitionsTopic(s.member));
  } else {
    std::ofstream(s.out_dir + "/config.yaml") << ConfigToYaml(s.cfg, true);
    s.WriteRunFile();
    spdlog::info("learner: run '{}', learner {:016x}{}", s.learner.run_id(), s.learner_id,
                 s.group ? fmt::format(", member 0 of a group of {}", s.group->size()) : "");
  }
  if (s.leader() && !sv.metrics_host.empty() && !s.metrics_server) {
    s.metrics_server = std::make_unique<metrics::ListedServer>(
        sv.metrics_host, sv.metrics_port, s.out_dir + "/endpoints.json", "learner", "learner");
    spdlog::info("learner: metrics at {} (listed in {}/endpoints.json)",
                 s.metrics_server->server().url(), s.out_dir);
  }
  if (s.leader() && !s.progress_files)
    s.progress_files = std::make_unique<ProgressFiles>(s.out_dir);
  s.Publish();  // the current weights, at once, for actors already waiting
  auto last_checkpoint = Clock::now(), last_data = Clock::now(), last_status = Clock::now();
  auto emit = [&](wire::LearnerState state, bool final_row = false) {
    if (!s.leader()) return;  // a group's status is member 0's
    s.last_status = s.MakeStatus(state);
    s.status_out.Write(s.last_status);
    s.Report(s.last_status, final_row);
    if (status) status(s.last_status);
  };
  ExperienceBatch batch;
  const auto stopping = [&] { return (stop && stop->load()) || s.stop_requested.load(); };
  if (s.group) {
    try {
      s.RunGroup(stopping, emit);
    } catch (const GroupAborted& e) {
      // A member died (or would not answer): this one's state, as of the last collective it
      // completed, goes into a checkpoint for the group's resume; then the process fails.
      spdlog::error("learner: member {}: {}; writing a checkpoint of this member", s.member,
                    e.what());
      try {
        s.SaveCheckpoint();
        spdlog::info("learner: member {}: checkpoint written at episode {}", s.member,
                     s.learner.episodes());
      } catch (const std::exception& w) {
        spdlog::error("learner: member {}: the checkpoint failed: {}", s.member, w.what());
      }
      emit(wire::LEARNER_STOPPING, true);
      throw;
    }
  }
  while (!s.group && !stopping()) {
    if (s.learner.budget_reached()) {
      s.finished = true;
      break;
    }
    if (s.learner.stopped_early()) {
      spdlog::info(
          "learner: {} evaluations without beating the best on the validation layouts; "
          "stopping early at episode {}",
          s.cfg.train.early_stop_evals, s.learner.episodes());
      s.finished = true;
      break;
    }
    bool busy = s.DrainEpisodes();
    // The run's last episode has been counted (and evaluated): no more learning, so that
    // final.ddq is the policy the last evaluation measured.
    if (s.learner.done()) continue;
    for (int taken = 0; taken < 64 && s.flow.InsertAllowed(agent.replay().size()) &&
                        s.experience.TakeBatch(&batch);
         ++taken) {
      s.Ingest(batch);
      busy = true;
    }
    if (s.flow.LearnAllowed(agent.replay().size())) {
      s.learner.Learn();
      s.flow.Learned();
      if (s.flow.learn_calls() % uint64_t(sv.publish_interval) == 0) s.Publish();
      busy = true;
    }
    const auto now = Clock::now();
    if (busy) {
      last_data = now;
    } else {
      s.experience.Wait(0.005);
      if (sv.idle_exit_seconds > 0 && Seconds(last_data, now) > sv.idle_exit_seconds) {
        spdlog::warn("learner: no data for {:.0f} s; stopping", sv.idle_exit_seconds);
        break;
      }
    }
    if (Seconds(last_status, now) >= sv.status_seconds) {
      last_status = now;
      emit(agent.replay().size() < s.cfg.learner.learning_starts ? wire::LEARNER_WARMUP
                                                                 : wire::LEARNER_TRAINING);
    }
    if (sv.checkpoint_seconds > 0 && Seconds(last_checkpoint, now) >= sv.checkpoint_seconds) {
      last_checkpoint = now;
      s.TryCheckpoint();
    }
  }
  if (s.leader() && s.finished && s.learner.EvalDue()) s.RunEval();
  if (s.group) s.CheckSameNetworks();
  s.Publish();
  s.SaveCheckpoint();
  // Say how it ended a few times, so every actor hears it before this participant goes.
  for (int k = 0; k < 5; ++k) {
    emit(s.finished ? wire::LEARNER_FINISHED : wire::LEARNER_STOPPING, k == 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
  }
}

void ServiceLearner::WriteResults() {
  Impl& s = *impl_;
  if (!s.leader()) return;  // a group's results are member 0's
  const auto& evals = s.learner.evals();
  WriteRunCurves(s.learner.history(), evals, s.cfg.train.moving_average, s.out_dir);
  s.DrawCurve();
  WriteSnapshot(s.out_dir + "/final.ddq", s.learner.MakeSnapshot(s.LastEval()));
  if (s.publisher) {
    // A run stopped between eval points has a policy no snapshots/ file holds.
    if (evals.empty() || evals.back().episode != s.learner.episodes())
      s.publisher->Publish(s.out_dir + "/final.ddq");
    // A stopped run is being shut down (often with its server): it does not wait long, and what
    // is left is pushed at the next start.
    s.publisher->Stop(s.finished ? 10.0 : 2.0);
  }
  RenderPolicyTrajectory(s.cfg, s.learner.weights(),
                         std::string("service ") + Name(s.cfg.learner.algorithm),
                         s.out_dir + "/trajectory.png");
}

bool ServiceLearner::finished() const { return impl_->finished; }
bool ServiceLearner::leader() const { return impl_->leader(); }
const std::vector<EpisodeRecord>& ServiceLearner::history() const {
  return impl_->learner.history();
}
const std::vector<EvalPoint>& ServiceLearner::evals() const { return impl_->learner.evals(); }
const wire::LearnerStatus& ServiceLearner::last_status() const { return impl_->last_status; }
EvalMetrics ServiceLearner::Evaluate(int episodes) const {
  return impl_->learner.Measure(episodes);
}

}  // namespace ddq
