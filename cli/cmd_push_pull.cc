// ddq push | pull: the model server's client (model_server/client.h, docs/MODEL_SERVER.md).
#include <spdlog/spdlog.h>

#include "cli/cli.h"
#include "core/io/files.h"
#include "model_server/client.h"
#include "model_server/store.h"

namespace ddq::cli {
namespace {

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

void RegisterPushPullCommands(CLI::App& app) {
  RegisterPush(app);
  RegisterPull(app);
}

}  // namespace ddq::cli
