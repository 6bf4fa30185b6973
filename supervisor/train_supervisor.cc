#include "supervisor/train_supervisor.h"

#include <fcntl.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include "core/dds/dds.h"
#include "core/dds/pinning.h"
#include "core/dds/wire_check.h"
#include "core/io/files.h"
#include "core/metrics/metrics.h"
#include "core/security/pki.h"
#include "learner/service/status_report.h"
#include "supervisor/launcher.h"
#include "trainingPubSubTypes.h"

namespace ddq::cli {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string ProgressLine(const wire::LearnerStatus& s, double elapsed, uint64_t episodes_at_start) {
  const double done = double(s.episodes() - std::min(s.episodes(), episodes_at_start));
  const double left = double(s.episode_budget() - std::min(s.episode_budget(), s.episodes()));
  const double eta = done > 0 ? elapsed / done * left : 0.0;
  std::string line = fmt::format(
      "episode {}/{}  reward(ma) {:.1f}  achieved(ma) {:.2f}  {:.0f} updates/s  {:.0f} inserts/s  "
      "spi {:.2f}  lag {:.0f}  actors {}  ETA {:.0f}s",
      s.episodes(), s.episode_budget(), s.mean_reward(), s.achievement_rate(),
      s.updates_per_second(), s.inserts_per_second(), s.samples_per_insert(), s.policy_lag_mean(),
      s.actors_seen(), eta);
  if (s.eval_episode() > 0)
    line +=
        fmt::format("  eval@{} {:.2f}", s.eval_episode(), StatusEvalMetric(s, "achievement_rate"));
  return line;
}

namespace {

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// A child that ddq train restarts when it dies: the learner, an actor, the model server.
struct Supervised {
  std::string name;               // "learner", "actor 3", "model server"
  std::vector<std::string> args;  // as started the first time
  std::string json_file, log_stem;
  pid_t pid = -1;
  bool running = false;
  int restarts = 0;
  std::deque<Clock::time_point> deaths;
  std::optional<Clock::time_point> due;  // a restart waiting out its backoff
  std::string last_exit;

  // The log of its current start: <stem>.log, then <stem>.log.1, .2 ... after restarts, so a
  // dead child's log is kept.
  std::string LogFile() const {
    std::string f = log_stem + ".log";
    if (restarts > 0) f += fmt::format(".{}", restarts);
    return f;
  }
  Clock::time_point started;
  void Start(Launcher& launcher, const std::vector<std::string>& with) {
    pid = launcher.Start(name, with, json_file, "", LogFile());
    running = true;
    started = Clock::now();
  }
};

// The last `lines` lines of `path` (at most its last 4 KB), each indented; "" when unreadable.
std::string LogTail(const std::string& path, int lines) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 4096);
  in.seekg(from);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  std::vector<std::string> all;
  std::stringstream ss(text);
  for (std::string line; std::getline(ss, line);) all.push_back(line);
  if (from > 0 && !all.empty()) all.erase(all.begin());  // a partial first line
  std::string out;
  for (size_t k = all.size() > size_t(lines) ? all.size() - size_t(lines) : 0; k < all.size(); ++k)
    out += "\n    " + all[k];
  return out;
}

// One row of <out>/metrics.jsonl, appended in one write (the learner appends its own rows to
// the same file, also one write each).
void AppendEventRow(const std::string& out, const nlohmann::json& row) {
  const std::string line = row.dump() + "\n";
  const int fd =
      ::open((out + "/metrics.jsonl").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  [[maybe_unused]] const ssize_t n = ::write(fd, line.data(), line.size());
  ::close(fd);
}

// The run's model server: a child `ddq serve` on loopback with the run's store (out/store) and a
// push token only the learner holds (out/model_server.token, mode 0600); reads need no token
// on loopback. If it dies it is started again on the same port (RestartDelay's policy); in a
// crash loop the run goes on without it.
struct RunModelServer {
  static constexpr const char* kName = "model server";
  std::string url, token_file;
  std::string host_port;  // of url, once it is up
  Supervised child;

  // False (with a warning) when it does not come up: training goes on without it.
  bool Start(Launcher& launcher, const std::string& out, const std::string& listen) {
    token_file = out + "/model_server.token";
    if (!fs::exists(token_file)) {
      std::ifstream random("/dev/urandom", std::ios::binary);
      unsigned char bytes[24];
      random.read(reinterpret_cast<char*>(bytes), sizeof(bytes));
      std::string hex;
      for (unsigned char b : bytes) hex += fmt::format("{:02x}", b);
      WriteFileAtomic(token_file, {hex + "\n"}, 0600);
    }
    const std::string address = out + "/model_server.json";
    fs::remove(address);
    child.name = kName;
    child.log_stem = out + "/logs/model_server";
    child.args = {"ddq",
                  "serve",
                  "--store",
                  out + "/store",
                  "--listen",
                  listen,
                  "--push-token-file",
                  token_file,
                  "--address-file",
                  address};
    child.Start(launcher, child.args);
    for (int k = 0; k < 200 && url.empty(); ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      try {
        url = nlohmann::json::parse(ReadFileBounded(address, 4096)).at("url").get<std::string>();
      } catch (const std::exception&) {
      }
      if (const Launcher::Child* c = launcher.Reap(); c && c->pid == child.pid) {
        child.running = false;
        break;
      }
    }
    if (url.empty()) {
      spdlog::warn("train: the model server did not start (see {}); training without it",
                   child.LogFile());
      return false;
    }
    // Restarts keep the port, so the learner's URL stays good.
    host_port = url.substr(url.find("://") + 3);
    child.args[5] = host_port;
    return true;
  }
};

}  // namespace

std::optional<double> RestartDelay(std::deque<std::chrono::steady_clock::time_point>* deaths,
                                   std::chrono::steady_clock::time_point now,
                                   const ServiceDef& policy) {
  deaths->push_back(now);
  while (!deaths->empty() && Seconds(deaths->front(), now) > policy.restart_window_seconds)
    deaths->pop_front();
  if (int(deaths->size()) > policy.restart_limit) return std::nullopt;
  const double doubled = policy.restart_backoff_seconds * std::pow(2.0, double(deaths->size() - 1));
  return std::min(doubled, std::max(30.0, policy.restart_backoff_seconds));
}

std::optional<RunFile> ReadRunFile(const std::string& path, pid_t pid) {
  try {
    const nlohmann::json j = nlohmann::json::parse(ReadFileBounded(path, 4096));
    // A learner group's member 0 runs under the mpirun that ddq train started: it names its
    // parent too (group_parent_pid).
    if (j.at("pid").get<pid_t>() != pid && j.value("group_parent_pid", pid_t(-1)) != pid)
      return std::nullopt;
    return RunFile{j.at("run_id").get<std::string>(),
                   std::stoull(j.at("learner_id").get<std::string>(), nullptr, 16)};
  } catch (const std::exception&) {
    return std::nullopt;  // not written yet (it is written atomically), or an older run's
  }
}

std::string CheckpointNote(const std::string& out) {
  std::string newest;
  std::error_code ec;
  for (const auto& f : fs::directory_iterator(out + "/checkpoints", ec)) {
    const std::string name = f.path().filename().string();
    if (name.rfind("ckpt-", 0) == 0 && f.path().extension() == ".ddq" && name > newest)
      newest = name;
  }
  if (newest.empty()) return "no checkpoint was written: a new start begins afresh";
  return "the newest checkpoint is " + out + "/checkpoints/" + newest;
}

void EnsureRunPki(const std::string& dir, int training_domain) {
  const std::string missing = pki::MissingPkiFile(dir);
  if (missing.empty()) {
    spdlog::info("train: DDS Security with the run's own PKI in {} (made earlier, reused)", dir);
    return;
  }
  if (fs::exists(dir + "/ca.cert.pem") || fs::exists(dir + "/ca.key.pem"))
    throw std::runtime_error("train: the run's PKI in " + dir + " is incomplete (" + missing +
                             " is missing); restore it, or delete " + dir +
                             " to make a new one (processes holding the old one are then shut "
                             "out)");
  pki::PkiOptions o;
  o.training_domain = training_domain;
  o.robots_domain = training_domain;  // the run has no robots: one domain rule
  pki::InitPki(dir, o);
  fs::permissions(dir, fs::perms::owner_all, fs::perm_options::replace);
  spdlog::info("train: DDS Security with the run's own PKI, made in {} (CA, one identity per role)",
               dir);
}

CoreSplit SplitCores(int cores) {
  CoreSplit s;
  while (s.learners * 2 <= 4 && s.learners * 2 <= cores / 2) s.learners *= 2;
  s.actors = std::max(1, cores - s.learners);
  return s;
}

TrainOutcome SuperviseTrain(const TrainPlan& plan, const std::atomic<bool>* stop) {
  DdqConfig cfg = plan.cfg;
  const int n = cfg.service.actors;
  if (n < 1) throw ConfigError("train: service.actors must be at least 1 here");
  if (plan.learners > n)
    throw ConfigError("train: --learners " + std::to_string(plan.learners) + " with " +
                      std::to_string(n) + " actors: every group member needs an actor of its own");
  fs::create_directories(plan.out);
  // Secure by default: with no dds.security_dir of the user's, the run makes its own PKI, and
  // every child joins with its role's identity; dds.allow_insecure runs without (warned).
  if (cfg.dds.security_dir.empty() && !cfg.dds.allow_insecure) {
    cfg.dds.security_dir = fs::absolute(plan.out + "/pki").string();
    EnsureRunPki(cfg.dds.security_dir, cfg.dds.domain);
  }
  dds::CheckSecurityChoice(cfg.dds, "ddq train");
  // The children read exactly this resolved config.
  const std::string launch = plan.out + "/launch.yaml";
  std::ofstream(launch) << ConfigToYaml(cfg);
  fs::create_directories(plan.out + "/logs");
  // Every process of this run lists its metrics here (a Prometheus file_sd list); an earlier
  // run's entries would name processes that are gone.
  const std::string endpoints = plan.out + "/endpoints.json";
  fs::remove(endpoints);
  Launcher launcher("train", 30.0, plan.program);  // seconds from SIGTERM to SIGKILL
  RunModelServer server;
  // --fresh is the learner's to carry out: it deletes the old checkpoints under --out's lock.
  std::vector<std::string> learner_args = {"ddq",
                                           "learner",
                                           "--config",
                                           launch,
                                           "--out",
                                           plan.out,
                                           plan.fresh ? "--fresh" : "--resume",
                                           "--json"};
  if (plan.learners > 1)
    learner_args.insert(learner_args.end(), {"--group-size", std::to_string(plan.learners)});
  // With DDS Security each child speaks as its own role (docs/SECURITY.md).
  const bool secure = !cfg.dds.security_dir.empty();
  if (secure) learner_args.insert(learner_args.end(), {"--set", "dds.security_role=learner"});
  if (plan.model_server && server.Start(launcher, plan.out, plan.model_server_listen)) {
    learner_args.insert(learner_args.end(), {"--model-server", server.url,
                                             "--model-server-token-file", server.token_file});
    metrics::RegisterEndpoint(endpoints, "model-server", "model_server", server.host_port);
  }
  // The status reader joins before the learner starts: with DDS Security the handshake takes
  // a moment, and a short run's last status (volatile) would be over before it was matched.
  DdsDef own = cfg.dds;
  if (secure) own.security_role = "launcher";
  using StatusReader = dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType>;
  // Made again when the learner's status stops arriving while it runs (below).
  auto participant = std::make_unique<dds::Participant>(own, "ddq-train");
  auto status =
      std::make_unique<StatusReader>(*participant, dds::kStatusTopic, dds::Channel::kStatus);
  const std::string run_file = plan.out + "/run.json";
  fs::remove(run_file);
  Supervised learner;
  learner.name = "learner";
  learner.args = learner_args;
  learner.json_file = plan.out + "/logs/learner.json";
  learner.log_stem = plan.out + "/logs/learner";
  learner.Start(launcher, learner.args);
  if (!server.url.empty())
    spdlog::info("train: snapshots at {}/v1/snapshots while it trains (store in {}/store)",
                 server.url, plan.out);
  const double stall = cfg.service.stall_seconds;
  std::string failure, failure_detail;
  bool learner_done = false;
  std::vector<Supervised> actors(size_t(std::max(0, n)));
  std::optional<RunFile> run;
  auto last_progress = Clock::now();
  // The run's own metrics page: the restarts, for Prometheus beside the children's pages.
  std::unique_ptr<metrics::ListedServer> page;
  if (!cfg.service.metrics_host.empty()) {
    try {
      page = std::make_unique<metrics::ListedServer>(cfg.service.metrics_host, 0, endpoints,
                                                     "launcher", "launcher");
    } catch (const std::exception& e) {
      spdlog::warn("train: no metrics page for the launcher: {}", e.what());
    }
  }
  const auto all = [&] {
    std::vector<Supervised*> v = {&learner};
    for (Supervised& a : actors) v.push_back(&a);
    if (!server.url.empty()) v.push_back(&server.child);
    return v;
  };
  const auto update_page = [&] {
    if (!page) return;
    metrics::MetricsText m;
    for (Supervised* c : all())
      m.Counter("ddq_train_restarts_total", "Children restarted after they died, by child.",
                c->restarts, {{"child", c->name}});
    int running = 0;
    for (Supervised* c : all()) running += c->running;
    m.Gauge("ddq_train_children_running", "Children of the run running now.", running);
    page->server().Set(m.str());
  };
  update_page();
  // A child that ended. A clean end of an actor means it heard that the learner has finished,
  // and of the learner that the run is done. Any other end is a death: the child is started
  // again after its backoff, the learner with --resume from its newest good checkpoint and its
  // run and learner ids (so the actors follow it at once), an actor with its id, the model
  // server on its port; a crash loop ends the run (the model server's: the run goes on without
  // it). An exit code of 2 is a bad command or config, which no restart mends. True when the
  // run must end.
  int actors_running = 0;
  const auto last_lines = [](const Supervised& c) {
    return "the last lines of " + c.LogFile() + ":" + LogTail(c.LogFile(), 8);
  };
  const auto ended = [&](const Launcher::Child& c) {
    Supervised* who = nullptr;
    for (Supervised* x : all())
      if (x->running && x->pid == c.pid) who = x;
    if (!who) return false;  // an earlier start's
    who->running = false;
    who->last_exit = DescribeExit(c.status);
    const bool clean = WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0;
    if (clean && who == &learner) return learner_done = true;
    if (clean && who != &server.child) {
      --actors_running;
      return false;
    }
    const std::string how =
        who->name + " (pid " + std::to_string(c.pid) + ") " + (clean ? "ended" : who->last_exit);
    if (WIFEXITED(c.status) && WEXITSTATUS(c.status) == 2 && who != &server.child) {
      failure = how + " (a bad command or config: see " + who->LogFile() + ")";
      failure_detail = last_lines(*who);
      return true;
    }
    const auto now = Clock::now();
    const std::optional<double> wait =
        cfg.service.restart_limit > 0 ? RestartDelay(&who->deaths, now, cfg.service) : std::nullopt;
    if (!wait) {
      const std::string loop =
          cfg.service.restart_limit > 0
              ? fmt::format("{}: {} deaths within {:.0f} s, over service.restart_limit ({})", how,
                            who->deaths.size(), cfg.service.restart_window_seconds,
                            cfg.service.restart_limit)
              : how + " (service.restart_limit is 0: no restarts)";
      if (who == &server.child) {
        spdlog::error("train: the model server: {}; training goes on without it", loop);
        return false;
      }
      failure = loop;
      failure_detail = last_lines(*who);
      return true;
    }
    who->due =
        now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*wait));
    spdlog::warn("train: {}; restarting it in {:.1f} s (restart {}; its log: {})", how, *wait,
                 who->restarts + 1, who->LogFile());
    AppendEventRow(plan.out, {{"event", "child_died"},
                              {"child", who->name},
                              {"how", who->last_exit},
                              {"restart_in_seconds", *wait},
                              {"restarts", who->restarts},
                              {"unix_time", double(WallMillis()) / 1000.0}});
    if (who == &learner) last_progress = now;  // its restart is not a stall
    return false;
  };
  // The restarts whose backoff is over.
  const auto restart_due = [&] {
    const auto now = Clock::now();
    for (Supervised* c : all()) {
      if (!c->due || *c->due > now) continue;
      c->due.reset();
      ++c->restarts;
      std::vector<std::string> args = c->args;
      if (c == &learner) {
        // Never --fresh again: that would delete the checkpoints it is to resume from.
        std::replace(args.begin(), args.end(), std::string("--fresh"), std::string("--resume"));
        if (run)
          args.insert(args.end(), {"--set", "service.run_id=" + run->run_id, "--set",
                                   fmt::format("service.learner_id={:016x}", run->learner_id)});
        last_progress = now;
      }
      c->Start(launcher, args);
      spdlog::info("train: {} started again (pid {}, restart {})", c->name, c->pid, c->restarts);
      AppendEventRow(plan.out, {{"event", "child_restarted"},
                                {"child", c->name},
                                {"pid", c->pid},
                                {"restarts", c->restarts},
                                {"unix_time", double(WallMillis()) / 1000.0}});
    }
    update_page();
  };
  // The learner names the run once it owns the domain (after its resume and its probe for
  // another learner). The actors are started on that run, and follow only that learner.
  const auto t_learner = Clock::now();
  while (!run && !stop->load() && failure.empty() && !learner_done) {
    if (learner.running) run = ReadRunFile(run_file, learner.pid);
    if (const Launcher::Child* c = launcher.Reap()) ended(*c);
    restart_due();
    if (!run && stall > 0 && Seconds(t_learner, Clock::now()) > stall)
      failure = fmt::format(
          "the learner (pid {}) has not started the run in {:.0f} s (service.stall_seconds)",
          learner.pid, stall);
    if (!run) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (run) {
    for (int i = 0; i < n; ++i, ++actors_running) {
      Supervised& a = actors[size_t(i)];
      a.name = "actor " + std::to_string(i);
      a.args = {"ddq",      "actor",
                "--config", launch,
                "--set",    "service.run_id=" + run->run_id,
                "--set",    fmt::format("service.learner_id={:016x}", run->learner_id),
                "--id",     std::to_string(i),
                "--actors", std::to_string(n),
                "--json"};
      a.args.insert(a.args.end(), {"--endpoints", endpoints});
      if (plan.learners > 1)
        a.args.insert(a.args.end(),
                      {"--set", "service.group_member=" + std::to_string(i % plan.learners)});
      if (secure) a.args.insert(a.args.end(), {"--set", "dds.security_role=actor"});
      a.json_file = plan.out + "/logs/actor-" + std::to_string(i) + ".json";
      a.log_stem = plan.out + "/logs/actor-" + std::to_string(i);
      a.Start(launcher, a.args);
    }
    update_page();
    spdlog::info(
        "train: run '{}': learner (pid {}) and {} actors on DDS domain {} ({}, DDS Security {}); "
        "results in {}",
        run->run_id, learner.pid, n, cfg.dds.domain, Name(cfg.dds.profile),
        secure ? Name(cfg.dds.protection) : "off", plan.out);
  }
  wire::LearnerStatus last;
  bool have_status = false;
  const auto t0 = Clock::now();
  // Liveness: a learner that runs, with actors running, but makes no progress the launcher
  // hears of (a pause past the DDS lease, after which Fast DDS 2.9 does not always match its
  // endpoints again; a hang) for half of service.learner_liveness_seconds has the launcher join
  // DDS again, and for all of it is killed, which restarts it with a participant of its own.
  bool rejoined = false;
  auto last_line = t0;
  // When the last actor ended (actors_gone_at is good while actors_gone).
  bool actors_gone = false;
  Clock::time_point actors_gone_at = t0;
  uint64_t episodes_at_start = 0;
  // Keeps the newest valid status of this run's learner (no other's); the first one sets the
  // progress line's baseline. Any change in episodes, inserts or updates is progress.
  const auto take_statuses = [&] {
    wire::LearnerStatus s;
    while (status->Take(&s)) {
      if (!CheckLearnerStatus(s).empty() || !run || s.run_id().to_string() != run->run_id ||
          s.learner_id() != run->learner_id)
        continue;
      if (!have_status) episodes_at_start = s.episodes();
      if (!have_status || s.episodes() != last.episodes() ||
          s.transitions_inserted() != last.transitions_inserted() ||
          s.q_updates() != last.q_updates())
        last_progress = Clock::now();
      last = s, have_status = true;
    }
  };
  while (run && failure.empty() && !learner_done) {
    if (stop->load()) break;
    if (status->Wait(0.1)) take_statuses();
    if (const Launcher::Child* c = launcher.Reap()) {
      if (ended(*c)) break;
      continue;
    }
    restart_due();
    const auto now = Clock::now();
    const double liveness = cfg.service.learner_liveness_seconds;
    const double unheard = Seconds(std::max(last_progress, learner.started), now);
    const bool watched = liveness > 0 && learner.running && actors_running > 0 &&
                         !(have_status && last.state() == wire::LEARNER_FINISHED);
    if (watched && unheard > liveness / 2 && !rejoined) {
      rejoined = true;
      spdlog::warn("train: no progress from the learner (pid {}) for {:.0f} s; joining DDS again",
                   learner.pid, unheard);
      status.reset();
      participant = std::make_unique<dds::Participant>(own, "ddq-train");
      status =
          std::make_unique<StatusReader>(*participant, dds::kStatusTopic, dds::Channel::kStatus);
    }
    if (watched && unheard > liveness) {
      spdlog::warn(
          "train: no progress from the learner (pid {}) for {:.0f} s "
          "(service.learner_liveness_seconds); killing it, to start it again",
          learner.pid, unheard);
      ::kill(learner.pid, SIGKILL);
      learner.started = now;  // one kill; its death restarts it
    }
    if (unheard < liveness / 2) rejoined = false;
    // A run that goes nowhere says why and ends, rather than printing the same line for ever.
    // A restarted learner says it is stopping or finished afresh.
    const bool learner_finished =
        have_status && last.state() == wire::LEARNER_FINISHED && learner.running;
    if (actors_running > 0 || learner_finished) {
      actors_gone = false;
    } else if (!actors_gone) {
      actors_gone = true, actors_gone_at = now;
    } else if (Seconds(actors_gone_at, now) > 10) {
      failure = fmt::format("all {} actors have ended and the learner has not finished", n);
      break;
    }
    if (stall > 0 && Seconds(last_progress, now) > stall && !learner_finished) {
      failure = have_status
                    ? fmt::format(
                          "no progress for {:.0f} s (service.stall_seconds): episode {}, {} "
                          "transitions inserted and {} Q updates, unchanged; {} of {} actors "
                          "running",
                          stall, last.episodes(), last.transitions_inserted(), last.q_updates(),
                          actors_running, n)
                    : fmt::format("no status from the learner for {:.0f} s (service.stall_seconds)",
                                  stall);
      break;
    }
    if (have_status && Seconds(last_line, now) >= cfg.train.progress_seconds) {
      last_line = now;
      spdlog::info("train: {}", ProgressLine(last, Seconds(t0, now), episodes_at_start));
    }
  }
  // The last progress line, however short the run.
  if (have_status)
    spdlog::info("train: {}",
                 ProgressLine(last, std::chrono::duration<double>(Clock::now() - t0).count(),
                              episodes_at_start));
  // A finished learner's actors end on their own once they hear it has finished (exit 0, their
  // counters saying so); on a loaded machine one may not have heard it yet when the learner's
  // process is gone. They get a few seconds before the stop.
  for (const auto until = Clock::now() + std::chrono::seconds(5);
       learner_done && actors_running > 0 && Clock::now() < until && !stop->load();) {
    if (const Launcher::Child* c = launcher.Reap()) {
      ended(*c);
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // The learner writes its final checkpoint when it gets SIGTERM; actors just stop.
  launcher.Stop();
  page.reset();
  if (!server.url.empty()) metrics::UnregisterEndpoint(endpoints, "model-server");
  // The learner's last words (finished or stopping, with its final counts) arrive while it
  // shuts down; the summary reports them rather than the last status before the stop.
  take_statuses();
  for (const Launcher::Child& c : launcher.children())
    if (failure.empty() && c.pid == learner.pid && !learner_done && !stop->load() &&
        !(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0))
      failure = "learner (pid " + std::to_string(c.pid) + ") " + DescribeExit(c.status);
  nlohmann::json j = have_status ? LearnerStatusJson(last) : nlohmann::json::object();
  // A short run can end before the status reader's DDS Security handshake does, so that no
  // status was heard at all (seen once in CI, on a loaded machine). The learner prints the same
  // fields at its end (ddq learner --json, into its json file): the summary takes them there.
  if (!have_status) {
    try {
      nlohmann::json printed = nlohmann::json::parse(ReadFileBounded(learner.json_file, 1 << 20));
      if (printed.is_object() && printed.contains("episodes")) {
        printed.erase("finished");
        j = std::move(printed);
      }
    } catch (const std::exception&) {
      // no such file, or not the learner's JSON: the summary has no learner fields
    }
  }
  j["out"] = plan.out;
  j["actors"] = n;
  j["wall_seconds"] = std::chrono::duration<double>(Clock::now() - t0).count();
  j["stopped"] = stop->load();
  j["dds_security"] = secure ? Name(cfg.dds.protection) : "off";
  nlohmann::json restarts = nlohmann::json::object();
  for (Supervised* c : all()) restarts[c->name] = c->restarts;
  j["restarts"] = restarts;
  if (!server.url.empty()) j["model_server"] = server.url;
  TrainOutcome outcome;
  outcome.failure = failure;
  outcome.failure_detail = failure_detail;
  outcome.stopped = stop->load();
  if (!failure.empty()) j["failed"] = failure;
  outcome.summary = j;
  return outcome;
}

}  // namespace ddq::cli
