#include "model_server/server.h"

#include <netinet/in.h>
#include <openssl/crypto.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstring>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "core/config/config.h"
#include "core/config/host_address.h"
#include "core/io/files.h"
#include "core/io/sha256.h"
#include "core/policy/policy.h"
#include "model_server/front_door.h"
#include "model_server/onnx/onnx_export.h"

// After Eigen (via the policy headers): httplib includes <resolv.h>, whose `_res` macro
// breaks Eigen's headers, which use `_res` as a parameter name.
#include <httplib.h>

#include "core/metrics/http_bind.h"

namespace ddq {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr size_t kMaxListLimit = 1000;
constexpr size_t kChunkBytes = 64 << 10;
// Upper bounds (seconds) of the latency histogram's buckets.
constexpr std::array<double, 12> kLatencyBuckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                    0.05,   0.1,   0.25,   0.5,   1.0,  2.5};

// What the request being handled on this thread is, for the logger that runs after it.
thread_local Clock::time_point tl_start;
thread_local const char* tl_route = "other";

// Text from a request (a path, a query name) may be any bytes: invalid UTF-8 is written as
// U+FFFD, where a plain dump() would throw out of the handler and end the server (found by
// tests/fuzz's fuzz_http: a GET of a path with a 0xA2 byte).
std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

void Error(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(Dump(json({{"error", message}})) + "\n", "application/json");
}

void Json(httplib::Response& res, int status, const json& j) {
  res.status = status;
  res.set_content(Dump(j) + "\n", "application/json");
}

// Constant-time: both sides are hashed to 32 bytes first, so neither the token's content nor its
// length shapes the comparison's timing.
bool TokenMatches(const std::string& given, const std::string& want) {
  const Sha256Digest a = Sha256(given), b = Sha256(want);
  return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

// If-None-Match: "*" or a list of (possibly weak) entity tags.
bool EtagListMatches(const std::string& header, const std::string& sha) {
  if (header.find('*') != std::string::npos) return true;
  return header.find(Quoted(sha)) != std::string::npos;
}

// "123" -> 123; nullopt for anything else (signs, spaces, overflow).
std::optional<size_t> ParseCount(const std::string& s) {
  if (s.empty() || s.size() > 12) return std::nullopt;
  size_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + size_t(c - '0');
  }
  return v;
}

// cpp-httplib's compiled library listens with a backlog of 5 (CPPHTTPLIB_LISTEN_BACKLOG), so a
// burst of connections (a fleet pulling at once, the bench's 16 clients) loses SYNs and waits
// for the kernel's 1 s retransmit. Linux lets listen() be called again on a listening socket to
// change its backlog; the socket is found as this process's listening TCP socket on `port`.
void RaiseListenBacklog(int port, int backlog) {
  for (int fd = 0; fd < 4096; ++fd) {
    int listening = 0;
    socklen_t len = sizeof(listening);
    if (::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &len) != 0 || !listening) continue;
    sockaddr_storage addr{};
    socklen_t alen = sizeof(addr);
    if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &alen) != 0) continue;
    int bound = -1;
    if (addr.ss_family == AF_INET) bound = ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
    if (addr.ss_family == AF_INET6)
      bound = ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
    if (bound == port) ::listen(fd, backlog);
  }
}

// One request's bytes in, the response's bytes out: a connection without a socket.
class MemoryStream : public httplib::Stream {
 public:
  explicit MemoryStream(const std::string& in) : in_(in) {}
  bool is_readable() const override { return pos_ < in_.size(); }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, size_t size) override {
    const size_t n = std::min(size, in_.size() - pos_);
    std::memcpy(ptr, in_.data() + pos_, n);
    pos_ += n;
    return ssize_t(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    out_.append(ptr, size);
    return ssize_t(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  socket_t socket() const override { return INVALID_SOCKET; }
  const std::string& out() const { return out_; }

 private:
  const std::string& in_;
  size_t pos_ = 0;
  std::string out_;
};

// httplib::Server::process_request is protected; a pointer to it taken in a derived class may
// be called on any Server.
struct RequestProcessor : httplib::Server {
  static bool Process(httplib::Server& s, httplib::Stream& strm) {
    bool closed = false;
    return (s.*&RequestProcessor::process_request)(strm, true, closed, nullptr);
  }
  // One request of a kept-alive connection: `*closed` when it must not be used again.
  static void Serve(httplib::Server& s, httplib::Stream& strm, bool close, bool* closed) {
    bool c = false;
    const bool ok = (s.*&RequestProcessor::process_request)(strm, close, c, nullptr);
    *closed = c || !ok;
  }
};

// A server whose accepted connections go to a FrontDoor, which runs each TLS handshake (over
// HTTPS) and reads each request's headers on its reactor and serves them on its workers;
// httplib's own threads only hand over.
class DoorServer : public httplib::Server {
 public:
  FrontDoor* door = nullptr;

 private:
  bool process_and_close_socket(socket_t sock) override {
    door->Adopt(sock);
    return true;
  }
};

}  // namespace

struct ModelServer::Impl {
  ModelServerOptions o;
  SnapshotStore store;
  std::unique_ptr<httplib::Server> http;
  std::unique_ptr<FrontDoor> door;  // destroyed before `http`, which it calls
  int port = 0;
  std::string address;  // the numeric address bound (ChooseBindAddress)

  // --- /metrics ---
  std::mutex metrics_mu;
  std::map<std::pair<std::string, int>, uint64_t> requests;  // (route, status) -> count
  std::array<uint64_t, kLatencyBuckets.size() + 1> latency_counts{};
  double latency_sum = 0;
  uint64_t latency_count = 0;
  std::atomic<uint64_t> body_bytes{0};
  std::atomic<uint64_t> pushes_added{0}, pushes_existing{0}, pushes_refused{0};

  std::mutex onnx_mu;
  std::map<std::string, std::shared_ptr<const std::string>> onnx_cache;  // snapshot sha -> model

  explicit Impl(ModelServerOptions opts) : o(std::move(opts)), store(o.store_dir, o.retention) {}

  bool Authorized(const httplib::Request& req, bool write) const {
    const std::string& want = write && !o.push_token.empty() ? o.push_token : o.token;
    if (want.empty()) return true;
    const std::string h = req.get_header_value("Authorization");
    constexpr std::string_view kBearer = "Bearer ";
    if (h.size() <= kBearer.size() || h.compare(0, kBearer.size(), kBearer) != 0) return false;
    return TokenMatches(h.substr(kBearer.size()), want);
  }

  // Runs before routing: limits, the path's id, the token.
  httplib::Server::HandlerResponse PreRoute(const httplib::Request& req, httplib::Response& res) {
    tl_start = Clock::now();
    tl_route = "other";
    size_t header_bytes = 0;
    for (const auto& [k, v] : req.headers) header_bytes += k.size() + v.size() + 4;
    if (header_bytes > o.max_header_bytes) {
      Error(res, 431,
            "request headers of " + std::to_string(header_bytes) + " bytes exceed the limit of " +
                std::to_string(o.max_header_bytes));
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.path == "/healthz") return httplib::Server::HandlerResponse::Unhandled;
    // The path is already percent-decoded here, so "%2e%2e" arrives as "..".
    constexpr std::string_view kPrefix = "/v1/snapshots/";
    if (req.path.compare(0, kPrefix.size(), kPrefix) == 0) {
      const std::string rest = req.path.substr(kPrefix.size());
      const std::string id = rest.substr(0, rest.find('/'));
      if (!ValidSnapshotId(id)) {
        Error(res, 400,
              "invalid snapshot id (want latest, best, a store id or a sha256): " +
                  Dump(json(id.substr(0, 80))));
        return httplib::Server::HandlerResponse::Handled;
      }
    } else if (req.path.find('\0') != std::string::npos ||
               req.path.find("..") != std::string::npos) {
      Error(res, 400, "invalid path");
      return httplib::Server::HandlerResponse::Handled;
    }
    const bool write = req.method != "GET" && req.method != "HEAD";
    if (!Authorized(req, write)) {
      res.set_header("WWW-Authenticate", "Bearer");
      Error(res, 401, "missing or wrong bearer token");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  void Log(const httplib::Request& req, const httplib::Response& res) {
    body_bytes += res.body.size();
    std::lock_guard<std::mutex> lock(metrics_mu);
    ++requests[{tl_route, res.status}];
    tl_route = "other";
    // Requests httplib answers itself before routing (e.g. a malformed Range: 416) were never
    // timed; they are counted but not observed.
    if (tl_start == Clock::time_point{}) return;
    const double seconds = std::chrono::duration<double>(Clock::now() - tl_start).count();
    tl_start = {};
    size_t b = 0;
    while (b < kLatencyBuckets.size() && seconds > kLatencyBuckets[b]) ++b;
    ++latency_counts[b];
    latency_sum += seconds;
    ++latency_count;
    if (res.status >= 500) spdlog::warn("serve: {} {} -> {}", req.method, req.path, res.status);
  }

  std::string MetricsText() {
    std::string t;
    t += "# HELP ddq_model_server_requests_total HTTP requests by route and status.\n";
    t += "# TYPE ddq_model_server_requests_total counter\n";
    std::lock_guard<std::mutex> lock(metrics_mu);
    for (const auto& [key, n] : requests)
      t += fmt::format("ddq_model_server_requests_total{{route=\"{}\",code=\"{}\"}} {}\n",
                       key.first, key.second, n);
    t += "# HELP ddq_model_server_request_duration_seconds Time to handle a request.\n";
    t += "# TYPE ddq_model_server_request_duration_seconds histogram\n";
    uint64_t cumulative = 0;
    for (size_t b = 0; b < kLatencyBuckets.size(); ++b) {
      cumulative += latency_counts[b];
      t += fmt::format("ddq_model_server_request_duration_seconds_bucket{{le=\"{}\"}} {}\n",
                       kLatencyBuckets[b], cumulative);
    }
    cumulative += latency_counts.back();
    t += fmt::format("ddq_model_server_request_duration_seconds_bucket{{le=\"+Inf\"}} {}\n",
                     cumulative);
    t += fmt::format("ddq_model_server_request_duration_seconds_sum {}\n", latency_sum);
    t += fmt::format("ddq_model_server_request_duration_seconds_count {}\n", latency_count);
    if (door) {
      const FrontDoorCounters& k = door->counters();
      t += "# HELP ddq_model_server_connections_open Client connections open now.\n";
      t += "# TYPE ddq_model_server_connections_open gauge\n";
      t += fmt::format("ddq_model_server_connections_open {}\n", door->open_connections());
      t += "# HELP ddq_model_server_connections_closed_total Connections refused or closed by "
           "the server's limits (docs/SECURITY.md, \"Slow clients\").\n";
      t += "# TYPE ddq_model_server_connections_closed_total counter\n";
      for (const auto& [why, n] :
           {std::pair<const char*, uint64_t>{"per_address", k.refused_per_address.load()},
            {"max_connections", k.refused_full.load()},
            {"header_timeout", k.header_timeouts.load()},
            {"idle", k.idle_closed.load()},
            {"headers_too_large", k.headers_too_large.load()},
            {"tls_handshake_failed", k.tls_failures.load()}})
        t += fmt::format("ddq_model_server_connections_closed_total{{reason=\"{}\"}} {}\n", why, n);
    }
    t += "# HELP ddq_model_server_response_bytes_total Response body bytes sent.\n";
    t += "# TYPE ddq_model_server_response_bytes_total counter\n";
    t += fmt::format("ddq_model_server_response_bytes_total {}\n", body_bytes.load());
    t += "# HELP ddq_model_server_pushes_total Snapshots pushed, by outcome.\n";
    t += "# TYPE ddq_model_server_pushes_total counter\n";
    t +=
        fmt::format("ddq_model_server_pushes_total{{outcome=\"added\"}} {}\n", pushes_added.load());
    t += fmt::format("ddq_model_server_pushes_total{{outcome=\"existing\"}} {}\n",
                     pushes_existing.load());
    t += fmt::format("ddq_model_server_pushes_total{{outcome=\"refused\"}} {}\n",
                     pushes_refused.load());
    t += "# HELP ddq_model_server_snapshots Snapshots in the store.\n";
    t += "# TYPE ddq_model_server_snapshots gauge\n";
    t += fmt::format("ddq_model_server_snapshots {}\n", store.size());
    t += "# HELP ddq_model_server_pending_deletes Dropped snapshots kept until downloads end.\n";
    t += "# TYPE ddq_model_server_pending_deletes gauge\n";
    t += fmt::format("ddq_model_server_pending_deletes {}\n", store.PendingDeletes());
    return t;
  }

  // The snapshot file; httplib cuts Range requests out of the provider's bytes (206 / 416).
  void GetSnapshot(const httplib::Request& req, httplib::Response& res) {
    tl_route = "/v1/snapshots/{id}";
    std::shared_ptr<SnapshotLease> lease = store.Lease(req.matches[1].str());
    if (!lease) return Error(res, 404, "no snapshot " + req.matches[1].str());
    const std::string& sha = lease->meta().sha256;
    res.set_header("ETag", Quoted(sha));
    res.set_header("Accept-Ranges", "bytes");
    res.set_header("X-Ddq-Snapshot-Id", std::to_string(lease->meta().id));
    res.set_header("Cache-Control", "no-cache");
    if (req.has_header("If-None-Match") &&
        EtagListMatches(req.get_header_value("If-None-Match"), sha)) {
      res.status = 304;
      return;
    }
    const size_t size = lease->bytes().size();
    // httplib checks a Range's syntax, but not that it falls inside a streamed body.
    for (const auto& [first, last] : req.ranges) {
      const bool suffix = first < 0 && last > 0;
      const bool inside = first >= 0 && size_t(first) < size && (last < 0 || last >= first);
      if (!suffix && !inside) {
        res.set_header("Content-Range", "bytes */" + std::to_string(size));
        return Error(res, 416,
                     "range " + req.get_header_value("Range") + " is outside the snapshot's " +
                         std::to_string(size) + " bytes");
      }
    }
    // The lease lives as long as the provider, i.e. until the response is done.
    res.set_content_provider(size, "application/octet-stream",
                             [this, lease](size_t offset, size_t length, httplib::DataSink& sink) {
                               const size_t n = std::min(length, kChunkBytes);
                               if (!sink.write(lease->bytes().data() + offset, n)) return false;
                               body_bytes += n;
                               return true;
                             });
  }

  void GetOnnx(const httplib::Request& req, httplib::Response& res) {
    tl_route = "/v1/snapshots/{id}/onnx";
    std::shared_ptr<SnapshotLease> lease = store.Lease(req.matches[1].str());
    if (!lease) return Error(res, 404, "no snapshot " + req.matches[1].str());
    std::shared_ptr<const std::string> model;
    {
      std::lock_guard<std::mutex> lock(onnx_mu);
      auto it = onnx_cache.find(lease->meta().sha256);
      if (it != onnx_cache.end()) model = it->second;
    }
    if (!model) {
      try {
        model = std::make_shared<const std::string>(
            ExportOnnx(ParsePolicy(lease->bytes(), "snapshot " + lease->meta().sha256)));
      } catch (const std::exception& e) {
        return Error(res, 500, std::string("cannot export: ") + e.what());
      }
      std::lock_guard<std::mutex> lock(onnx_mu);
      if (onnx_cache.size() > 64) onnx_cache.clear();
      onnx_cache[lease->meta().sha256] = model;
    }
    const std::string etag = ToHex(Sha256(*model));
    res.set_header("ETag", Quoted(etag));
    if (req.has_header("If-None-Match") &&
        EtagListMatches(req.get_header_value("If-None-Match"), etag)) {
      res.status = 304;
      return;
    }
    res.set_content(*model, "application/octet-stream");
  }

  void List(const httplib::Request& req, httplib::Response& res) {
    tl_route = "/v1/snapshots";
    size_t offset = 0, limit = 100;
    for (const auto& [name, value] : req.params) {
      const std::optional<size_t> v = ParseCount(value);
      if (name == "offset" && v) {
        offset = *v;
      } else if (name == "limit" && v && *v >= 1 && *v <= kMaxListLimit) {
        limit = *v;
      } else {
        return Error(res, 400,
                     "bad query parameter " + Dump(json(name)) + " (offset >= 0, limit 1-" +
                         std::to_string(kMaxListLimit) + ")");
      }
    }
    json list = json::array();
    for (const StoredSnapshot& s : store.List(offset, limit)) list.push_back(SnapshotJson(s));
    const size_t total = store.size();
    json j = {{"snapshots", list}, {"total", total}, {"offset", offset}, {"limit", limit}};
    if (offset + list.size() < total) j["next_offset"] = offset + list.size();
    Json(res, 200, j);
  }

  void Push(const httplib::Request& req, httplib::Response& res) {
    tl_route = "POST /v1/snapshots";
    bool pin = false;
    for (const auto& [name, value] : req.params) {
      if (name == "pin" && (value == "1" || value == "true")) {
        pin = true;
      } else if (!(name == "pin" && (value == "0" || value == "false"))) {
        return Error(res, 400, "bad query parameter " + Dump(json(name)) + " (pin=0|1)");
      }
    }
    if (req.body.empty()) return Error(res, 400, "empty body: send the snapshot file");
    try {
      const SnapshotStore::AddResult r = store.Add(req.body, "pushed snapshot", pin);
      (r.added ? pushes_added : pushes_existing)++;
      if (r.added)
        spdlog::info("serve: stored snapshot {} (version {}, episode {}, run {})", r.snapshot.id,
                     r.snapshot.version, r.snapshot.episode, r.snapshot.run_id);
      json j = SnapshotJson(r.snapshot);
      j["added"] = r.added;
      j["removed_ids"] = r.removed_ids;
      Json(res, r.added ? 201 : 200, j);
    } catch (const SnapshotError& e) {
      ++pushes_refused;
      Error(res, 422, e.what());
    } catch (const ConfigError& e) {
      ++pushes_refused;
      Error(res, 422, e.what());
    }
  }

  void Pin(const httplib::Request& req, httplib::Response& res, bool pinned) {
    tl_route = "/v1/snapshots/{id}/pin";
    const std::string id = req.matches[1].str();
    std::optional<StoredSnapshot> entry = store.Find(id);
    if (!entry || !store.SetPinned(std::to_string(entry->id), pinned))
      return Error(res, 404, "no snapshot " + id);
    entry->pinned = pinned;
    json j = SnapshotJson(*entry);
    // Unpinning may let retention drop it at once.
    j["stored"] = store.Find(std::to_string(entry->id)).has_value();
    Json(res, 200, j);
  }

  void Routes() {
    auto& s = *http;
    s.set_pre_routing_handler(
        [this](const httplib::Request& req, httplib::Response& res) { return PreRoute(req, res); });
    s.set_logger(
        [this](const httplib::Request& req, const httplib::Response& res) { Log(req, res); });
    s.Get("/healthz", [this](const httplib::Request&, httplib::Response& res) {
      tl_route = "/healthz";
      Json(res, 200, {{"status", "ok"}, {"snapshots", store.size()}});
    });
    s.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
      tl_route = "/metrics";
      res.set_content(MetricsText(), "text/plain; version=0.0.4");
    });
    s.Get("/v1/snapshots", [this](const httplib::Request& q, httplib::Response& r) { List(q, r); });
    s.Post("/v1/snapshots",
           [this](const httplib::Request& q, httplib::Response& r) { Push(q, r); });
    s.Get(R"(/v1/snapshots/([^/]+))",
          [this](const httplib::Request& q, httplib::Response& r) { GetSnapshot(q, r); });
    s.Get(R"(/v1/snapshots/([^/]+)/meta)", [this](const httplib::Request& q, httplib::Response& r) {
      tl_route = "/v1/snapshots/{id}/meta";
      const auto m = store.Find(q.matches[1].str());
      if (!m) return Error(r, 404, "no snapshot " + q.matches[1].str());
      Json(r, 200, SnapshotJson(*m));
    });
    s.Get(R"(/v1/snapshots/([^/]+)/onnx)",
          [this](const httplib::Request& q, httplib::Response& r) { GetOnnx(q, r); });
    s.Post(R"(/v1/snapshots/([^/]+)/pin)",
           [this](const httplib::Request& q, httplib::Response& r) { Pin(q, r, true); });
    s.Delete(R"(/v1/snapshots/([^/]+)/pin)",
             [this](const httplib::Request& q, httplib::Response& r) { Pin(q, r, false); });
    s.set_error_handler(
        [max_body = o.max_body_bytes](const httplib::Request& req, httplib::Response& res) {
          // httplib cuts a Range out of whatever body goes out, error bodies included: a 404 to
          // a resuming `ddq pull` (bytes=N-) went out sliced, or past its end as an empty 416.
          // The request is the server's own object, so the ranges are dropped for its reply.
          const_cast<httplib::Request&>(req).ranges.clear();
          if (!res.body.empty()) return;  // a handler's own error
          if (res.status == 404) {
            Error(res, 404, "no route " + req.method + " " + req.path.substr(0, 80));
          } else if (res.status == 416) {
            Error(res, 416, "the Range header is malformed or outside the snapshot");
          } else if (res.status == 413) {
            Error(res, 413,
                  "request body too large (the server takes snapshots of up to " +
                      std::to_string(max_body) + " bytes)");
          } else if (res.status >= 400) {
            Error(res, res.status, "refused with HTTP " + std::to_string(res.status));
          }
        });
    s.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            spdlog::error("serve: {}", e.what());
            Error(res, 500, e.what());
          } catch (...) {
            Error(res, 500, "unknown error");
          }
        });
  }
};

ModelServer::ModelServer(ModelServerOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {
  Impl& m = *impl_;
  if (m.o.tls_cert_file.empty() != m.o.tls_key_file.empty())
    throw std::runtime_error("TLS needs both a certificate and a key file");
  auto door_server = std::make_unique<DoorServer>();
  FrontDoorOptions d;
  // Over HTTPS the front door runs each handshake on its reactor, inside the header deadline.
  if (!m.o.tls_cert_file.empty()) d.tls = ServerTlsContext(m.o.tls_cert_file, m.o.tls_key_file);
  d.header_seconds = m.o.header_seconds;
  d.idle_seconds = m.o.idle_seconds;
  d.per_address = m.o.per_address;
  d.max_connections = m.o.max_connections;
  // Room for the request line: the precise limit (and its 431) is PreRoute's; this one bounds
  // what a connection can make the reactor hold.
  d.max_header_bytes = m.o.max_header_bytes + 8192;
  d.workers = std::max(2, m.o.threads);
  httplib::Server* srv = door_server.get();
  m.door = std::make_unique<FrontDoor>(d, [srv](httplib::Stream& st, bool close, bool* closed) {
    RequestProcessor::Serve(*srv, st, close, closed);
  });
  door_server->door = m.door.get();
  m.http = std::move(door_server);
  // With the front door, httplib's threads only hand accepted sockets over: two are plenty.
  m.http->new_task_queue = [] { return new httplib::ThreadPool(2); };
  m.http->set_keep_alive_max_count(100000);
  // Headers and body go out in separate writes: with Nagle's algorithm a small response waits
  // for the client's delayed ACK (40 ms on Linux) on every keep-alive request.
  m.http->set_tcp_nodelay(true);
  BindExclusively(*m.http);
  m.http->set_payload_max_length(
      std::min(m.o.max_body_bytes, size_t(SnapshotStore::kMaxSnapshotBytes)));
  m.http->set_read_timeout(10, 0);
  m.http->set_write_timeout(10, 0);
  m.Routes();
  if (!m.o.listen) return;
  const BindAddress bind = ChooseBindAddress(m.o.host, "model server", m.o.resolve);
  if (!bind.note.empty()) spdlog::info("model server: {}", bind.note);
  m.address = bind.address;
  if (m.o.port == 0) {
    m.port = m.http->bind_to_any_port(m.address);
  } else {
    m.port = m.http->bind_to_port(m.address, m.o.port) ? m.o.port : -1;
  }
  if (m.port <= 0)
    throw std::runtime_error("cannot listen on " + HostPort(m.address, m.o.port) +
                             " (address in use, or not an address of this host?)");
  RaiseListenBacklog(m.port, 256);
}

ModelServer::~ModelServer() { Stop(); }

int ModelServer::port() const { return impl_->port; }

std::string ModelServer::url() const {
  const std::string scheme = impl_->o.tls_cert_file.empty() ? "http" : "https";
  // Over TLS the certificate names the host, so the URL keeps the name the server was given
  // (a client tries each of its addresses); over HTTP it names the address bound.
  const bool name = !impl_->o.tls_cert_file.empty() && !impl_->o.host.empty() &&
                    !IsIpv4Literal(impl_->o.host) && !IsIpv6Literal(impl_->o.host);
  return scheme + "://" + HostPort(name ? impl_->o.host : impl_->address, impl_->port);
}

void ModelServer::Run() { impl_->http->listen_after_bind(); }

void ModelServer::Stop() {
  if (impl_ && impl_->http) impl_->http->stop();
  if (impl_ && impl_->door) impl_->door->Stop();
}

SnapshotStore& ModelServer::store() { return impl_->store; }

std::string ModelServer::HandleRequestBytes(const std::string& request) {
  MemoryStream stream(request);
  RequestProcessor::Process(*impl_->http, stream);
  return stream.out();
}

std::string ExposureProblem(const std::string& host, bool read_token, bool allow_insecure) {
  const bool loopback = host == "localhost" || host == "::1" || host == "[::1]" ||
                        (IsIpv4Literal(host) && host.rfind("127.", 0) == 0);
  if (loopback || read_token || allow_insecure) return "";
  return "serve: --listen " + host +
         " is beyond loopback and there is no --token-file: anyone who can reach it could read "
         "every snapshot (and push, with no --push-token-file). Give --token-file FILE (clients "
         "then pass --token-file too), or --allow-insecure to serve openly";
}

}  // namespace ddq
