// Live metrics of a running process, for Prometheus and for people (docs/OPERATIONS.md):
//   - MetricsText builds a page in Prometheus' text exposition format (version 0.0.4);
//   - MetricsServer serves the newest page at GET /metrics from a thread of its own;
//   - RegisterEndpoint lists the server in a run folder's endpoints.json, which is a Prometheus
//     file_sd target list, so one scrape config finds every process of a run.
// The owner builds a page from its own state on its own thread and hands it over (Set), so the
// HTTP thread never reads training state.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/config/host_address.h"

namespace ddq::metrics {

using Labels = std::vector<std::pair<std::string, std::string>>;

class MetricsText {
 public:
  // One sample of the family `name` (snake_case, a counter's ends in _total). The family's
  // # HELP and # TYPE lines come before its first sample; a family's samples must be added one
  // after another. A non-finite value is written as NaN, +Inf or -Inf.
  void Counter(std::string_view name, std::string_view help, double value,
               const Labels& labels = {});
  void Gauge(std::string_view name, std::string_view help, double value, const Labels& labels = {});
  const std::string& str() const { return text_; }

 private:
  void Add(std::string_view type, std::string_view name, std::string_view help, double value,
           const Labels& labels);
  std::string text_;
  std::string family_;  // the family of the newest sample
};

// "{a=\"x\",b=\"y\"}" with backslash, quote and newline escaped; "" when there are no labels.
std::string FormatLabels(const Labels& labels);

class MetricsServer {
 public:
  // Binds host:port (port 0: any free port) and serves from a thread. Throws std::runtime_error
  // naming the address when it cannot bind. `host` is an address or a host name; a name is
  // resolved once and one of its addresses bound, as ChooseBindAddress says (and logs).
  MetricsServer(const std::string& host, int port, const HostResolver& resolve = SystemResolve);
  ~MetricsServer();  // stops serving
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  // The page that GET /metrics answers with from now on (until then: an empty page).
  void Set(std::string text);
  int port() const { return port_; }
  // "127.0.0.1:9464", as Prometheus names a target: the address bound, not the name it came
  // from, so a scraper dials what is served; for 0.0.0.0, this host's name.
  std::string target() const;
  std::string url() const;  // "http://127.0.0.1:9464/metrics"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string address_;  // the numeric address bound
  int port_ = 0;
};

// Adds (or replaces) the entry `name` in `file`, a JSON list of Prometheus file_sd target groups:
//   [{"targets": ["127.0.0.1:9464"], "labels": {"job": "ddq", "role": "learner",
//     "name": "learner", "pid": "1234", "url": "http://127.0.0.1:9464/metrics"}}, ...]
// Safe against other processes doing the same (flock on "<file>.lock"); written atomically, so a
// reader never sees half a file. A file that is not such a list is replaced, with a warning
// naming it. Throws SnapshotError when the folder cannot be written.
void RegisterEndpoint(const std::string& file, const std::string& name, const std::string& role,
                      const std::string& target, const std::string& path = "/metrics");
// Removes the entry `name` (nothing when it is not there, or the file does not exist).
void UnregisterEndpoint(const std::string& file, const std::string& name);

// A MetricsServer listed in an endpoints file for its lifetime (unlisted when destroyed).
class ListedServer {
 public:
  // `endpoints_file` empty: serve, but list nowhere.
  ListedServer(const std::string& host, int port, const std::string& endpoints_file,
               const std::string& name, const std::string& role);
  ~ListedServer();
  ListedServer(const ListedServer&) = delete;
  ListedServer& operator=(const ListedServer&) = delete;
  MetricsServer& server() { return server_; }

 private:
  MetricsServer server_;
  std::string file_, name_;
};

}  // namespace ddq::metrics
