// The model server's client (docs/MODEL_SERVER.md): push a snapshot, fetch one into memory, or
// pull one to a file that is verified before it appears under its name. `ddq push`, `ddq pull`,
// `ddq eval --snapshot URL`, `ddq actor --snapshot URL` and the learner's publisher use it.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace ddq {

// A refused or failed request: what() names the server, the request and the reason (the
// server's own {"error"} text when it sent one). status is the HTTP status, or 0 when no
// response arrived (refused, reset, timed out).
class ModelServerError : public std::runtime_error {
 public:
  ModelServerError(const std::string& what, int status)
      : std::runtime_error(what), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

struct ClientOptions {
  std::string token;         // sent as "Authorization: Bearer <token>" when not empty
  std::string ca_cert_file;  // for https://: trust this CA (PEM); empty = the system's
  double timeout_seconds = 10;
};

// "http://host:port" or "https://host:port" (an optional trailing "/"), with the port given.
// Throws std::invalid_argument naming the URL otherwise.
struct ServerUrl {
  std::string scheme, host;
  int port = 0;
  std::string Text() const { return scheme + "://" + host + ":" + std::to_string(port); }
};
ServerUrl ParseServerUrl(const std::string& url);
// True when `s` looks like a server URL rather than a file path.
inline bool IsServerUrl(const std::string& s) {
  return s.rfind("http://", 0) == 0 || s.rfind("https://", 0) == 0;
}
// "http://h:p/v1/snapshots/best" -> (server "http://h:p", id "best"); a bare server URL names
// "latest". Throws std::invalid_argument for any other path.
std::pair<std::string, std::string> SplitSnapshotUrl(const std::string& url);

class ModelClient {
 public:
  ModelClient(const std::string& server_url, ClientOptions options = {});
  ~ModelClient();

  // Adds the snapshot file's bytes; returns the server's JSON for the entry (with "added").
  nlohmann::json Push(const std::string& snapshot_bytes, bool pin = false);
  // One listing entry, or the listing page.
  nlohmann::json Meta(const std::string& id);
  nlohmann::json List(size_t offset = 0, size_t limit = 100);
  // The whole snapshot in memory, its SHA-256 checked against the ETag.
  std::string Fetch(const std::string& id);

  struct PullOptions {
    double retry_seconds = 60;        // keep retrying a lost connection this long (from its loss)
    double max_bytes_per_second = 0;  // 0 = no limit (a slow link, or a test)
    std::function<void(const std::string&)> log;  // progress and retries, one line each
  };
  struct PullResult {
    nlohmann::json meta;
    uint64_t bytes = 0;
    uint64_t resumed_at = 0;  // bytes already held when the last resume began (0: none)
    int resumes = 0;
    bool unchanged = false;  // `out` already held exactly this snapshot
  };
  // Downloads snapshot `id` to "<out>.part" (resuming with Range after a lost connection, or
  // from a .part left by an earlier pull of the same snapshot), verifies its SHA-256 against the
  // server's and its envelope, config and Q-network (ParsePolicy), then renames it to `out`. On
  // any failure `out` is untouched, a .part that cannot be right is removed, and it throws
  // ModelServerError / SnapshotError with the reason.
  PullResult Pull(const std::string& id, const std::string& out, const PullOptions& options);

  const std::string& url() const { return url_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string url_;
};

}  // namespace ddq
