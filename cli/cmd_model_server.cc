// ddq serve | push | pull: the model server and its client (docs/MODEL_SERVER.md).
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "cli/cli.h"
#include "cli/signals.h"
#include "core/io/files.h"
#include "model_server/client.h"
#include "model_server/server.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;

void AddClientOptions(CLI::App* cmd, std::string* server, std::string* token_file,
                      std::string* ca_file) {
  cmd->add_option("--server", *server, "the model server, e.g. http://127.0.0.1:8470")->required();
  cmd->add_option("--token-file", *token_file, "file holding the bearer token");
  cmd->add_option("--ca-cert", *ca_file, "for https: trust this CA certificate (PEM)");
}

ClientOptions MakeClientOptions(const std::string& token_file, const std::string& ca_file) {
  ClientOptions o;
  if (!token_file.empty()) o.token = ReadTokenFile(token_file);
  o.ca_cert_file = ca_file;
  return o;
}

void RegisterServe(CLI::App& app) {
  auto* cmd = app.add_subcommand("serve", "the model server: a snapshot store over HTTP");
  struct Args {
    std::string store, listen = "127.0.0.1:8470", token_file, push_token_file, cert, key,
                       address_file;
    int keep_last = 50;
    bool no_keep_best = false;
    int threads = 32;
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
  cmd->add_option("--tls-cert", a->cert, "serve HTTPS with this certificate (PEM)");
  cmd->add_option("--tls-key", a->key, "and this private key (PEM)");
  cmd->add_option("--keep-last", a->keep_last, "retention: the newest snapshots kept")
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--no-keep-best", a->no_keep_best,
                "retention: do not also keep each run's best snapshot");
  cmd->add_option("--threads", a->threads, "connections served at once (default 32)")
      ->check(CLI::Range(2, 1024));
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
    o.max_body_bytes = a->max_snapshot_bytes;
    o.retention.keep_last = a->keep_last;
    o.retention.keep_best = !a->no_keep_best;
    const auto* stop = InstallStopSignals();
    ModelServer server(o);
    if (o.host != "127.0.0.1" && o.host != "localhost" && o.host != "::1" && o.token.empty())
      spdlog::warn("serve: listening on {} with no --token-file: anyone who can reach it can read",
                   o.host);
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

void RegisterPush(CLI::App& app) {
  auto* cmd = app.add_subcommand("push", "add a snapshot file to a model server's store");
  struct Args {
    std::string server, token_file, ca, snapshot;
    bool pin = false, json = false;
  };
  auto a = std::make_shared<Args>();
  AddClientOptions(cmd, &a->server, &a->token_file, &a->ca);
  cmd->add_option("--snapshot", a->snapshot, "the snapshot file (.ddq)")->required();
  cmd->add_flag("--pin", a->pin, "keep it whatever retention says");
  cmd->add_flag("--json", a->json, "print the server's JSON for the entry");
  cmd->callback([a] {
    const std::string bytes = ReadFileBounded(a->snapshot, SnapshotStore::kMaxSnapshotBytes);
    ModelClient client(a->server, MakeClientOptions(a->token_file, a->ca));
    const nlohmann::json j = client.Push(bytes, a->pin);
    if (a->json) {
      PrintMetrics(j, true);
    } else {
      spdlog::info("push: {} is snapshot {} ({}; version {}, sha256 {})", a->snapshot,
                   j.value("id", uint64_t(0)), j.value("added", false) ? "added" : "already stored",
                   j.value("version", uint64_t(0)), j.value("sha256", ""));
    }
  });
}

void RegisterPull(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "pull", "download a snapshot, verify it, and only then put it in place (resumes with Range)");
  struct Args {
    std::string server, token_file, ca, id = "latest", out;
    double retry_seconds = 60, limit_rate = 0;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  AddClientOptions(cmd, &a->server, &a->token_file, &a->ca);
  cmd->add_option("--id", a->id, "latest (default), best, a store id or a sha256");
  cmd->add_option("--out", a->out, "where the verified snapshot goes")->required();
  cmd->add_option("--retry-seconds", a->retry_seconds,
                  "keep retrying a lost connection this long (default 60)")
      ->check(CLI::Range(0.0, 86400.0));
  cmd->add_option("--limit-rate", a->limit_rate, "bytes per second at most (0 = no limit)")
      ->check(CLI::Range(0.0, 1e12));
  cmd->add_flag("--json", a->json, "print one JSON object on stdout");
  cmd->callback([a] {
    if (!ValidSnapshotId(a->id))
      throw ConfigError("--id '" + a->id + "': want latest, best, a store id or a sha256");
    ModelClient client(a->server, MakeClientOptions(a->token_file, a->ca));
    ModelClient::PullOptions po;
    po.retry_seconds = a->retry_seconds;
    po.max_bytes_per_second = a->limit_rate;
    po.log = [](const std::string& line) { spdlog::info("pull: {}", line); };
    const auto r = client.Pull(a->id, a->out, po);
    nlohmann::json j = r.meta;
    j["out"] = a->out;
    j["bytes"] = r.bytes;
    j["resumes"] = r.resumes;
    j["resumed_at"] = r.resumed_at;
    j["unchanged"] = r.unchanged;
    if (a->json) {
      PrintMetrics(j, true);
    } else {
      spdlog::info("pull: {} {} (snapshot {}, version {}, {} bytes, sha256 {})", a->out,
                   r.unchanged ? "is already up to date" : "verified", j.value("id", uint64_t(0)),
                   j.value("version", uint64_t(0)), r.bytes, j.value("sha256", ""));
    }
  });
}

}  // namespace

std::string ReadTokenFile(const std::string& path) {
  std::string t = ReadFileBounded(path, 4096);
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
  if (t.empty()) throw ConfigError("token file '" + path + "' is empty");
  if (t.find_first_of(" \t\r\n") != std::string::npos)
    throw ConfigError("token file '" + path + "' must hold one token on one line");
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 0077))
    spdlog::warn("token file '{}' can be read by other users (chmod 600 it)", path);
  return t;
}

void RegisterModelServerCommands(CLI::App& app) {
  RegisterServe(app);
  RegisterPush(app);
  RegisterPull(app);
}

}  // namespace ddq::cli
