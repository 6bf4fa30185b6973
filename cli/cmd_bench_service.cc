// ddq bench ingest | broadcast | service: the distributed service's figures (docs/SCALING.md).
//   ingest     the learner's ingest path (take, CheckTransitionBatch, replay insert) fed by
//              synthetic publishers at full speed: transitions accepted into replay per second
//   broadcast  weight-broadcast latency: publish -> actors validated and swapped in
//   service    environment steps/s of `ddq train` with 1 and 2 actors, against SyncTrainer
// Every participant uses the local profile (shared memory + 127.0.0.1) on a domain of its own
// (60-69), so a bench never talks to a test or a real run. The measurements are in bench/.
#include <memory>
#include <optional>

#include "bench/broadcast_bench.h"
#include "bench/ingest_bench.h"
#include "bench/serve_bench.h"
#include "bench/service_bench.h"
#include "cli/cli.h"
#include "cli/signals.h"

namespace ddq::cli {
namespace {

// Prints a bench's figures, or exits 130 when a signal cut it short.
void PrintUnlessStopped(const std::optional<nlohmann::json>& j, bool json) {
  if (!j) throw StoppedBySignal();
  PrintMetrics(*j, json);
}

// --security: the bench's participants with DDS Security, a scratch PKI of their own.
void AddSecurityOption(CLI::App* cmd, std::string* security) {
  cmd->add_option("--security", *security,
                  "DDS Security of the bench's participants: none, sign or encrypt (a scratch "
                  "PKI; docs/SECURITY.md, \"Costs\")")
      ->check(CLI::IsMember({"none", "sign", "encrypt"}));
}

void RegisterBenchIngest(CLI::App* parent) {
  auto* cmd = parent->add_subcommand(
      "ingest",
      "learner ingest (take, validate, replay insert) from synthetic publishers at full speed");
  auto opts = std::make_shared<ConfigOptions>();
  auto b = std::make_shared<bench::IngestBenchOptions>();
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--seconds", b->seconds, "measured seconds (after 0.5 s of warm-up)")
      ->check(CLI::Range(0.5, 120.0));
  cmd->add_option("--publishers", b->publishers,
                  "synthetic publishers (threads, one participant each)")
      ->check(CLI::Range(1, 16));
  cmd->add_option("--batch", b->batch, "transitions per TransitionBatch")
      ->check(CLI::Range(1, 65535));
  cmd->add_option("--depth", b->depth, "flow-control window in batches (service.history_depth)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--domain", b->domain, "DDS domain of the bench (60-69)")
      ->check(CLI::Range(60, 69));
  AddSecurityOption(cmd, &b->security);
  cmd->callback([opts, b] {
    const DdqConfig cfg = Load(*opts);
    PrintUnlessStopped(bench::RunIngestBench(cfg, *b, InstallStopSignals()), opts->json);
  });
}

void RegisterBenchBroadcast(CLI::App* parent) {
  auto* cmd = parent->add_subcommand(
      "broadcast", "weight-broadcast latency: publish -> actors validated and swapped in");
  auto opts = std::make_shared<ConfigOptions>();
  auto b = std::make_shared<bench::BroadcastBenchOptions>();
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--samples", b->samples, "weight samples measured (after 5 warm-up ones)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--actors", b->actors, "receivers (threads, one participant each)")
      ->check(CLI::Range(1, 32));
  cmd->add_option("--interval-ms", b->interval_ms, "milliseconds between publications")
      ->check(CLI::Range(1.0, 1000.0));
  cmd->add_option("--domain", b->domain, "DDS domain of the bench (60-69)")
      ->check(CLI::Range(60, 69));
  AddSecurityOption(cmd, &b->security);
  cmd->callback([opts, b] {
    const DdqConfig cfg = Load(*opts);
    PrintUnlessStopped(bench::RunBroadcastBench(cfg, *b, InstallStopSignals()), opts->json);
  });
}

void RegisterBenchService(CLI::App* parent) {
  auto* cmd = parent->add_subcommand(
      "service", "environment steps/s of ddq train (1 and 2 actors) vs the synchronous trainer");
  auto opts = std::make_shared<ConfigOptions>();
  auto b = std::make_shared<bench::ServiceBenchOptions>();
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--seconds", b->seconds, "measured seconds per configuration")
      ->check(CLI::Range(1.0, 600.0));
  cmd->add_option("--warmup", b->warmup, "seconds of learning before each measurement")
      ->check(CLI::Range(0.0, 600.0));
  cmd->add_option("--domain", b->domain,
                  "DDS domain of the 1-actor run (the 2-actor run uses the next; 60-68)")
      ->check(CLI::Range(60, 68));
  cmd->callback([opts, b] {
    const DdqConfig cfg = Load(*opts);
    PrintUnlessStopped(bench::RunServiceBench(cfg, *b, InstallStopSignals()), opts->json);
  });
}

}  // namespace

void RegisterBenchServe(CLI::App* parent) {
  auto* cmd = parent->add_subcommand(
      "serve", "model server downloads/s and latency, 16 keep-alive clients on loopback");
  auto b = std::make_shared<bench::ServeBenchOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--clients", b->clients, "concurrent keep-alive clients (default 16)")
      ->check(CLI::Range(1, 256));
  cmd->add_option("--seconds", b->seconds, "seconds per phase (default 3)")
      ->check(CLI::Range(0.2, 60.0));
  cmd->add_option("--max-requests", b->max_requests, "requests per phase at most")
      ->check(CLI::Range(uint64_t(1), uint64_t(100000000)));
  cmd->add_option("--snapshot", b->snapshot,
                  "serve this file (default: a default-config snapshot)");
  cmd->add_option("--threads", b->threads, "the server's connection threads (default 32)")
      ->check(CLI::Range(2, 1024));
  cmd->add_option("--slow-connections", b->slow_connections,
                  "hold this many idle or trickling connections open throughout (50 per "
                  "loopback address from 127.0.0.10)")
      ->check(CLI::Range(0, 10000));
  cmd->add_flag("--tls", b->tls,
                "serve HTTPS with a scratch PKI (the slow connections stall their handshakes)");
  cmd->add_flag("--json", *json, "print one JSON object on stdout");
  cmd->callback(
      [b, json] { PrintUnlessStopped(bench::RunServeBench(*b, InstallStopSignals()), *json); });
}

void RegisterServiceBenchCommands(CLI::App* bench) {
  RegisterBenchServe(bench);
  RegisterBenchIngest(bench);
  RegisterBenchBroadcast(bench);
  RegisterBenchService(bench);
}

}  // namespace ddq::cli
