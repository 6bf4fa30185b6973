#include "bench/serve_bench.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "bench/bench_util.h"
#include "core/base/rng.h"
#include "core/config/run_config.h"
#include "core/io/files.h"
#include "core/io/sha256.h"
#include "core/policy/policy.h"
#include "core/policy/q_policy.h"
#include "core/security/pki.h"
#include "model_server/server.h"

// After Eigen (see model_server/server.cc).
#include <httplib.h>

namespace ddq::bench {
namespace {

// The snapshot of a freshly initialised default-config Q-network: what a default run serves.
std::string DefaultSnapshot() {
  const DdqConfig cfg = LoadConfig("", {});
  Rng rng(1);
  return PolicySnapshotBytes(cfg, nn::Mlp(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng), 1,
                             "bench");
}

struct Phase {
  double seconds = 0;
  uint64_t requests = 0;
  std::vector<double> latencies_ms;
};

// `clients` threads, each on its own keep-alive connection, GET `path` until the time or the
// count runs out; every response must be a 200 of `want_bytes` bytes (0 = any size).
// `ca`: the CA file an https URL's certificate is checked against.
Phase RunPhase(const std::string& url, const std::string& ca, const std::string& path,
               const ServeBenchOptions& o, size_t want_bytes, const std::atomic<bool>* stop) {
  std::atomic<uint64_t> issued{0};
  std::mutex mu;
  Phase phase;
  std::string failure;
  const auto t0 = Clock::now();
  const auto deadline =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.seconds));
  std::vector<std::thread> threads;
  for (int c = 0; c < o.clients; ++c) {
    threads.emplace_back([&] {
      httplib::Client client(url);
      if (!ca.empty()) client.set_ca_cert_path(ca.c_str());
      client.set_keep_alive(true);
      client.set_tcp_nodelay(true);
      std::vector<double> lat;
      while (Clock::now() < deadline && !(stop && stop->load()) && issued++ < o.max_requests) {
        const auto a = Clock::now();
        const httplib::Result r = client.Get(path);
        const auto b = Clock::now();
        if (!r || r->status != 200 || (want_bytes && r->body.size() != want_bytes)) {
          std::lock_guard<std::mutex> lock(mu);
          failure = path + ": " +
                    (r ? "HTTP " + std::to_string(r->status) + ", " +
                             std::to_string(r->body.size()) + " bytes"
                       : httplib::to_string(r.error()));
          return;
        }
        lat.push_back(Seconds(a, b) * 1e3);
      }
      std::lock_guard<std::mutex> lock(mu);
      phase.latencies_ms.insert(phase.latencies_ms.end(), lat.begin(), lat.end());
    });
  }
  for (auto& t : threads) t.join();
  if (!failure.empty()) throw std::runtime_error("bench serve: " + failure);
  phase.seconds = Seconds(t0, Clock::now());
  phase.requests = phase.latencies_ms.size();
  return phase;
}

// The slow clients: connections from 127.0.0.10 and up (50 an address, under the server's
// per-address cap), half sending a header line a second until `done`; over TLS half of them
// stop halfway through a ClientHello instead.
class SlowClients {
 public:
  SlowClients(int n, int port, bool tls) {
    if (n <= 0) return;
    rlimit lim{};
    ::getrlimit(RLIMIT_NOFILE, &lim);
    const rlim_t want = std::min<rlim_t>(lim.rlim_max, rlim_t(2 * n + 512));
    if (lim.rlim_cur < want) lim.rlim_cur = want, ::setrlimit(RLIMIT_NOFILE, &lim);
    for (int k = 0; k < n; ++k) {
      const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
      sockaddr_in from{}, to{};
      from.sin_family = to.sin_family = AF_INET;
      ::inet_pton(AF_INET, ("127.0.0." + std::to_string(10 + k / 50)).c_str(), &from.sin_addr);
      ::inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
      to.sin_port = htons(uint16_t(port));
      if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&from), sizeof from) != 0 ||
          ::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) {
        if (fd >= 0) ::close(fd);
        throw std::runtime_error("bench serve: slow connection " + std::to_string(k) +
                                 " could not be made");
      }
      fds_.push_back(fd);
      // A TLS record header that promises a 512-byte handshake message, and 5 bytes of it.
      static const char kPartialHello[] = "\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03";
      if (k % 2 && tls) ::send(fd, kPartialHello, sizeof kPartialHello - 1, MSG_NOSIGNAL);
      if (k % 2 && !tls) ::send(fd, "GET /healthz HTTP/1.1\r\n", 23, MSG_NOSIGNAL);
    }
    if (tls) return;
    trickle_ = std::thread([this] {
      while (!done_.load()) {
        for (size_t k = 1; k < fds_.size(); k += 2)
          ::send(fds_[k], "X-Slow: 1\r\n", 11, MSG_NOSIGNAL);
        for (int t = 0; t < 10 && !done_.load(); ++t)
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
  }
  ~SlowClients() {
    done_ = true;
    if (trickle_.joinable()) trickle_.join();
    for (int fd : fds_) ::close(fd);
  }

 private:
  std::vector<int> fds_;
  std::atomic<bool> done_{false};
  std::thread trickle_;
};

}  // namespace

std::optional<nlohmann::json> RunServeBench(const ServeBenchOptions& o,
                                            const std::atomic<bool>* stop) {
  const std::string bytes = o.snapshot.empty()
                                ? DefaultSnapshot()
                                : ReadFileBounded(o.snapshot, SnapshotStore::kMaxSnapshotBytes);
  ScratchDir dir("serve_bench");
  ModelServerOptions so;
  so.store_dir = dir.path + "/store";
  so.port = 0;
  so.threads = o.threads;
  if (o.slow_connections > 0) so.header_seconds = 3600;  // the slow clients stay all along
  std::string ca;
  if (o.tls) {
    pki::InitPki(dir.path + "/pki", pki::PkiOptions{});
    ca = dir.path + "/pki/ca.cert.pem";
    so.tls_cert_file = dir.path + "/pki/model-server.cert.pem";
    so.tls_key_file = dir.path + "/pki/model-server.key.pem";
  }
  ModelServer server(so);
  server.store().Add(bytes, o.snapshot.empty() ? "default snapshot" : o.snapshot);
  // A few entries for the listing to page through, as a run's store would have.
  std::thread http([&] { server.Run(); });
  struct Joiner {
    ModelServer& s;
    std::thread& t;
    ~Joiner() {
      s.Stop();
      t.join();
    }
  } joiner{server, http};
  for (int k = 0; k < 100; ++k) {
    httplib::Client probe(server.url());
    if (!ca.empty()) probe.set_ca_cert_path(ca.c_str());
    if (probe.Get("/healthz")) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  const SlowClients slow(o.slow_connections, server.port(), o.tls);
  spdlog::info(
      "bench serve: {} clients over {}, {:.0f} s per phase, a {} byte snapshot, {} slow "
      "connections open",
      o.clients, o.tls ? "HTTPS" : "HTTP", o.seconds, bytes.size(), o.slow_connections);
  ServeBenchOptions warm = o;
  warm.seconds = std::min(0.5, o.seconds);
  const std::string url = server.url();
  RunPhase(url, ca, "/v1/snapshots/latest", warm, bytes.size(), stop);
  const Phase health = RunPhase(url, ca, "/healthz", o, 0, stop);
  const Phase dl = RunPhase(url, ca, "/v1/snapshots/latest", o, bytes.size(), stop);
  const Phase list = RunPhase(url, ca, "/v1/snapshots", o, 0, stop);
  if (stop && stop->load()) return std::nullopt;

  auto rate = [](const Phase& p) { return double(p.requests) / std::max(1e-9, p.seconds); };
  nlohmann::json j = {
      {"clients", o.clients},
      {"server_threads", o.threads},
      {"slow_connections", o.slow_connections},
      {"tls", o.tls},
      {"snapshot_bytes", bytes.size()},
      {"downloads", dl.requests},
      {"downloads_per_second", rate(dl)},
      {"download_megabytes_per_second", rate(dl) * double(bytes.size()) / 1e6},
      {"p50_ms", Percentile(dl.latencies_ms, 0.50)},
      {"p99_ms", Percentile(dl.latencies_ms, 0.99)},
      {"max_ms", Percentile(dl.latencies_ms, 1.0)},
      {"list_requests_per_second", rate(list)},
      {"list_p99_ms", Percentile(list.latencies_ms, 0.99)},
      {"healthz_requests_per_second", rate(health)},
      {"healthz_p99_ms", Percentile(health.latencies_ms, 0.99)},
      {"hardware_threads", std::thread::hardware_concurrency()},
  };
  return j;
}

}  // namespace ddq::bench
