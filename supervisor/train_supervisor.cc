#include "supervisor/train_supervisor.h"

#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "core/dds/dds.h"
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

// The run's model server: a child `ddq serve` on loopback with the run's store (out/store) and a
// push token only the learner holds (out/model_server.token, mode 0600); reads need no token
// on loopback. If it dies it is started again on the same port.
struct RunModelServer {
  static constexpr const char* kName = "model server";
  static constexpr int kMaxRestarts = 20;
  std::string url, token_file;
  std::string host_port;  // of url, once it is up
  std::vector<std::string> args;
  std::string log;
  int restarts = 0;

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
    log = out + "/logs/model_server.log";
    args = {"ddq",
            "serve",
            "--store",
            out + "/store",
            "--listen",
            listen,
            "--push-token-file",
            token_file,
            "--address-file",
            address};
    launcher.Start(kName, args, "", log);
    for (int k = 0; k < 200 && url.empty(); ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      try {
        url = nlohmann::json::parse(ReadFileBounded(address, 4096)).at("url").get<std::string>();
      } catch (const std::exception&) {
      }
      const auto& kids = launcher.children();
      if (url.empty() && !kids.empty() && kids.back().name == kName && !kids.back().running) break;
      launcher.Reap();
    }
    if (url.empty()) {
      spdlog::warn("train: the model server did not start (see {}); training without it", log);
      return false;
    }
    // Restarts keep the port, so the learner's URL stays good.
    host_port = url.substr(url.find("://") + 3);
    args[5] = host_port;
    return true;
  }

  void Restart(Launcher& launcher, const std::string& how) {
    if (++restarts > kMaxRestarts) {
      spdlog::error("train: the model server {} ({} restarts); training goes on without it", how,
                    kMaxRestarts);
      return;
    }
    spdlog::warn("train: the model server {}; starting it again (log: {}.{})", how, log, restarts);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    launcher.Start(kName, args, "", log + "." + std::to_string(restarts));
  }
};

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

std::optional<RunFile> ReadRunFile(const std::string& path, pid_t pid) {
  try {
    const nlohmann::json j = nlohmann::json::parse(ReadFileBounded(path, 4096));
    if (j.at("pid").get<pid_t>() != pid) return std::nullopt;
    return RunFile{j.at("run_id").get<std::string>(),
                   std::stoull(j.at("learner_id").get<std::string>(), nullptr, 16)};
  } catch (const std::exception&) {
    return std::nullopt;  // not written yet (it is written atomically), or an older run's
  }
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

TrainOutcome SuperviseTrain(const TrainPlan& plan, const std::atomic<bool>* stop) {
  DdqConfig cfg = plan.cfg;
  const int n = cfg.service.actors;
  if (n < 1) throw ConfigError("train: service.actors must be at least 1 here");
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
  dds::Participant participant(own, "ddq-train");
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status(
      participant, dds::kStatusTopic, dds::Channel::kStatus);
  const std::string run_file = plan.out + "/run.json";
  fs::remove(run_file);
  const pid_t learner_pid = launcher.Start("learner", learner_args, plan.out + "/logs/learner.json",
                                           "", plan.out + "/logs/learner.log");
  if (!server.url.empty())
    spdlog::info("train: snapshots at {}/v1/snapshots while it trains (store in {}/store)",
                 server.url, plan.out);
  const double stall = cfg.service.stall_seconds;
  std::string failure;
  bool learner_done = false;
  // A child that ended: the model server is started again (the learner goes on without it,
  // and its publisher pushes what it missed); an actor that ended cleanly heard that the
  // learner has finished (which is then writing its results). True when the run must end.
  int actors_running = 0;
  const auto ended = [&](const Launcher::Child& c) {
    if (c.name == RunModelServer::kName) {
      server.Restart(launcher, DescribeExit(c.status));
      return false;
    }
    const bool clean = WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0;
    if (clean && c.name != "learner") {
      --actors_running;
      return false;
    }
    if (clean)
      learner_done = true;
    else
      failure = c.name + " (pid " + std::to_string(c.pid) + ") " + DescribeExit(c.status);
    return true;
  };
  // The learner names the run once it owns the domain (after its resume and its probe for
  // another learner). The actors are started on that run, and follow only that learner.
  std::optional<RunFile> run;
  const auto t_learner = Clock::now();
  while (!run && !stop->load() && failure.empty() && !learner_done) {
    run = ReadRunFile(run_file, learner_pid);
    if (const Launcher::Child* c = launcher.Reap()) ended(*c);
    if (!run && stall > 0 && Seconds(t_learner, Clock::now()) > stall)
      failure = fmt::format(
          "the learner (pid {}) has not started the run in {:.0f} s (service.stall_seconds)",
          learner_pid, stall);
    if (!run) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (run) {
    for (int i = 0; i < n; ++i, ++actors_running) {
      std::vector<std::string> args = {
          "ddq",      "actor",
          "--config", launch,
          "--set",    "service.run_id=" + run->run_id,
          "--set",    fmt::format("service.learner_id={:016x}", run->learner_id),
          "--id",     std::to_string(i),
          "--actors", std::to_string(n),
          "--json"};
      args.insert(args.end(), {"--endpoints", endpoints});
      if (secure) args.insert(args.end(), {"--set", "dds.security_role=actor"});
      const std::string stem = plan.out + "/logs/actor-" + std::to_string(i);
      launcher.Start("actor " + std::to_string(i), args, stem + ".json", "", stem + ".log");
    }
    spdlog::info(
        "train: run '{}': learner (pid {}) and {} actors on DDS domain {} ({}, DDS Security {}); "
        "results in {}",
        run->run_id, learner_pid, n, cfg.dds.domain, Name(cfg.dds.profile),
        secure ? Name(cfg.dds.protection) : "off", plan.out);
  }
  wire::LearnerStatus last;
  bool have_status = false;
  const auto t0 = Clock::now();
  auto last_line = t0, last_progress = t0;
  // When the last actor ended (actors_gone_at is good while actors_gone).
  bool actors_gone = false;
  Clock::time_point actors_gone_at = t0;
  uint64_t episodes_at_start = 0;
  // Keeps the newest valid status of this run's learner (no other's); the first one sets the
  // progress line's baseline. Any change in episodes, inserts or updates is progress.
  const auto take_statuses = [&] {
    wire::LearnerStatus s;
    while (status.Take(&s)) {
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
    if (status.Wait(0.1)) take_statuses();
    if (const Launcher::Child* c = launcher.Reap()) {
      if (ended(*c)) break;
      continue;
    }
    const auto now = Clock::now();
    // A run that goes nowhere says why and ends, rather than printing the same line for ever.
    const bool learner_finished = have_status && last.state() == wire::LEARNER_FINISHED;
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
  // The learner writes its final checkpoint when it gets SIGTERM; actors just stop.
  launcher.Stop();
  if (!server.url.empty()) metrics::UnregisterEndpoint(endpoints, "model-server");
  // The learner's last words (finished or stopping, with its final counts) arrive while it
  // shuts down; the summary reports them rather than the last status before the stop.
  take_statuses();
  for (const Launcher::Child& c : launcher.children())
    if (failure.empty() && c.name == "learner" && !learner_done && !stop->load() &&
        !(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0))
      failure = "learner (pid " + std::to_string(c.pid) + ") " + DescribeExit(c.status);
  nlohmann::json j = have_status ? LearnerStatusJson(last) : nlohmann::json::object();
  j["out"] = plan.out;
  j["actors"] = n;
  j["wall_seconds"] = std::chrono::duration<double>(Clock::now() - t0).count();
  j["stopped"] = stop->load();
  j["dds_security"] = secure ? Name(cfg.dds.protection) : "off";
  if (!server.url.empty()) j["model_server"] = server.url;
  TrainOutcome outcome;
  outcome.failure = failure;
  outcome.stopped = stop->load();
  if (!failure.empty()) j["failed"] = failure;
  outcome.summary = j;
  return outcome;
}

}  // namespace ddq::cli
