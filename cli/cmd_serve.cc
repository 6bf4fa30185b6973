// ddq serve: the model server, a snapshot store over HTTP(S) (model_server/server.h,
// docs/MODEL_SERVER.md).
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "cli/cli.h"
#include "cli/signals.h"
#include "core/io/files.h"
#include "model_server/server.h"

namespace ddq::cli {
namespace {

void RegisterServe(CLI::App& app) {
  auto* cmd = app.add_subcommand("serve", "the model server: a snapshot store over HTTP");
  struct Args {
    std::string store, listen = "127.0.0.1:8470", token_file, push_token_file, cert, key,
                       address_file;
    int keep_last = 50;
    bool no_keep_best = false;
    int threads = 32;
    bool allow_insecure = false;
    double header_seconds = 10;
    int per_address = 64, max_connections = 4096;
    uint64_t max_snapshot_bytes = SnapshotStore::kMaxSnapshotBytes;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--store", a->store, "the store's directory (created if missing)")->required();
  cmd->add_option(
      "--listen", a->listen,
      "HOST:PORT or [IPV6]:PORT to bind (default 127.0.0.1:8470; port 0 = any free port; a "
      "name binds its first IPv4 address, else its first IPv6 one)");
  cmd->add_option("--token-file", a->token_file,
                  "bearer token required on every route but /healthz");
  cmd->add_option("--push-token-file", a->push_token_file,
                  "bearer token required to add or pin snapshots (default: --token-file's)");
  cmd->add_flag("--allow-insecure", a->allow_insecure,
                "listen beyond loopback with no --token-file: anyone who can reach it can read "
                "(warned on every start)");
  cmd->add_option("--tls-cert", a->cert, "serve HTTPS with this certificate (PEM)");
  cmd->add_option("--tls-key", a->key, "and this private key (PEM)");
  cmd->add_option("--keep-last", a->keep_last, "retention: the newest snapshots kept")
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--no-keep-best", a->no_keep_best,
                "retention: do not also keep each run's best snapshot");
  cmd->add_option("--threads", a->threads, "connections served at once (default 32)")
      ->check(CLI::Range(2, 1024));
  cmd->add_option("--header-seconds", a->header_seconds,
                  "a request's whole headers must arrive within this (else 408); trickling "
                  "does not extend it")
      ->check(CLI::Range(0.5, 3600.0));
  cmd->add_option("--per-address", a->per_address,
                  "connections at once from one client address (more: 503)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--max-connections", a->max_connections, "connections at once in all")
      ->check(CLI::Range(2, 1000000));
  cmd->add_option("--max-snapshot-bytes", a->max_snapshot_bytes,
                  "largest push accepted (default 256 MiB; larger is a 413)")
      ->check(CLI::Range(uint64_t(1024), uint64_t(SnapshotStore::kMaxSnapshotBytes)));
  cmd->add_option("--address-file", a->address_file,
                  "write {\"url\": ...} here once listening (for --listen with port 0)");
  cmd->callback([a] {
    ModelServerOptions o;
    o.store_dir = a->store;
    std::tie(o.host, o.port) = SplitListen(a->listen, "--listen");
    if (!a->token_file.empty()) o.token = ReadTokenFile(a->token_file);
    if (!a->push_token_file.empty()) o.push_token = ReadTokenFile(a->push_token_file);
    o.tls_cert_file = a->cert;
    o.tls_key_file = a->key;
    o.threads = a->threads;
    o.header_seconds = a->header_seconds;
    o.per_address = a->per_address;
    o.max_connections = a->max_connections;
    o.max_body_bytes = a->max_snapshot_bytes;
    o.retention.keep_last = a->keep_last;
    o.retention.keep_best = !a->no_keep_best;
    // Refused before anything binds; allowed with --allow-insecure, and then warned.
    if (const std::string why = ExposureProblem(o.host, !o.token.empty(), false); !why.empty()) {
      if (!a->allow_insecure) throw ConfigError(why);
      spdlog::warn(
          "serve: listening on {} with no --token-file (--allow-insecure): anyone who "
          "can reach it can read every snapshot",
          o.host);
    }
    const auto* stop = InstallStopSignals();
    ModelServer server(o);
    if (!a->address_file.empty())
      WriteFileAtomic(a->address_file,
                      {nlohmann::json({{"url", server.url()}, {"pid", ::getpid()}}).dump() + "\n"});
    spdlog::info("serve: {} snapshots in {}; listening on {}", server.store().size(), o.store_dir,
                 server.url());
    std::thread http([&] { server.Run(); });
    while (!stop->load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    server.Stop();
    http.join();
    spdlog::info("serve: stopped");
    throw StoppedBySignal();
  });
}

}  // namespace

void RegisterServeCommands(CLI::App& app) { RegisterServe(app); }

}  // namespace ddq::cli
