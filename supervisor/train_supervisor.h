// `ddq train`'s supervisor (docs/SERVICE.md): one learner, the run's model server and N actors on
// this machine, as child processes of the ddq program, watched until the run ends. The learner
// starts first and names the run (run.json); the actors start on that run and follow only its
// learner. A child that dies is started again after a backoff (the learner with --resume from
// its newest good checkpoint, an actor with its id, the model server on its port); a crash loop,
// a bad command or config (exit code 2), a learner that never starts the run, all actors gone,
// or no progress for service.stall_seconds ends the run, with the reason. The command
// (cmd_service.cc) parses, calls SuperviseTrain and prints; everything else is here.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/config/run_config.h"
#include "idl/training_fwd.h"

namespace ddq::cli {

struct TrainPlan {
  DdqConfig cfg;             // resolved; cfg.service.actors (>= 1) is the number of actors
  std::string out;           // the run folder: checkpoints, results, logs, store
  bool fresh = false;        // start over (the learner deletes the old checkpoints)
  int learners = 1;          // a learner group of this many members (ddq learner --group-size);
                             // actor i feeds member i mod learners
  bool model_server = true;  // a child `ddq serve` for the run's snapshots
  std::string model_server_listen = "127.0.0.1:0";
  std::string program = "/proc/self/exe";  // the ddq binary the children run
};

// What `ddq train --cores N` runs (docs/SCALING.md, "What ddq train chooses"). Measured here: one
// learner core keeps 0.19 actor cores busy at the default samples per insert, and a group of 2
// makes 1.34x the Learn calls of one learner; each member's share of a 128-batch stays at the
// GEMM rate down to 32 columns, so the group stops at 4. The learners take the cores first, as
// many as a power of two up to 4 and half the cores; the actors take the rest (at least one).
struct CoreSplit {
  int learners = 1, actors = 1;
};
CoreSplit SplitCores(int cores);

struct TrainOutcome {
  nlohmann::json summary;      // the learner's last status, and the run's out, actors, wall time
  std::string failure;         // why the run was ended; empty when it finished or was stopped
  std::string failure_detail;  // lines that say more (a dead child's last log lines), or ""
  bool stopped = false;        // by `stop`
};

// Runs the plan until the learner finishes, `stop` becomes true, or the run fails; every child
// is stopped (the learner writes its final checkpoint) before it returns. Throws on what stops
// it from starting at all (a bad plan, DDS refusing).
TrainOutcome SuperviseTrain(const TrainPlan& plan, const std::atomic<bool>* stop);

// The restart policy (docs/SERVICE.md, "Supervision") for a child that died at `now`, whose
// earlier deaths are in `deaths` (this one is added, and those older than
// policy.restart_window_seconds dropped): the seconds to wait before it is started again
// (restart_backoff_seconds, doubled for each earlier death in the window, at most 30 s), or
// nullopt when the deaths in the window are more than policy.restart_limit: a crash loop.
std::optional<double> RestartDelay(std::deque<std::chrono::steady_clock::time_point>* deaths,
                                   std::chrono::steady_clock::time_point now,
                                   const ServiceDef& policy);

// The run's own DDS Security files (docs/SECURITY.md, "Secure by default"): `dir` holds a
// complete PKI already (a resumed run) and is reused, or holds none and one is made for
// `training_domain` (the CA's key stays in it, mode 0600). A PKI with files missing is refused,
// naming the first: a new CA would shut out the processes that hold the old one.
void EnsureRunPki(const std::string& dir, int training_domain);

// Where a stopped or failed run would resume from, for its last message: "the newest
// checkpoint is <out>/checkpoints/ckpt-000004000.ddq", or, when none has been written,
// "no checkpoint was written: a new start begins afresh".
std::string CheckpointNote(const std::string& out);

// The progress line: episodes against the budget, the moving averages, the rates and an ETA
// from the episodes done since `episodes_at_start` in `elapsed` seconds.
std::string ProgressLine(const wire::LearnerStatus& s, double elapsed, uint64_t episodes_at_start);

// <out>/run.json as the learner with `pid` wrote it once it owned the domain: the run and the
// learner that the supervisor and its actors follow. nullopt until it is there, or when it is
// another process's (an earlier run's) or does not parse.
struct RunFile {
  std::string run_id;
  uint64_t learner_id = 0;
};
std::optional<RunFile> ReadRunFile(const std::string& path, pid_t pid);

}  // namespace ddq::cli
