// ddq bench serve: the model server and 16 keep-alive clients on loopback, in this process:
// downloads of the latest snapshot per second with their latency, and listings per second,
// beside /healthz (the HTTP floor) measured in the same run.
#pragma once

#include <atomic>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace ddq::bench {

struct ServeBenchOptions {
  int clients = 16;                // concurrent keep-alive connections
  double seconds = 3.0;            // per phase (healthz, downloads, listings), after a warm-up
  uint64_t max_requests = 500000;  // per phase, whatever the time
  std::string snapshot;            // file to serve; empty = a default-config snapshot
  int threads = 32;                // the server's (ModelServerOptions::threads)
  // Connections held open through every phase from other loopback addresses (50 each from
  // 127.0.0.10, .11, ...): half idle, half sending a header line a second and never finishing
  // (the server's header deadline is lifted for the bench, so they stay).
  int slow_connections = 0;
  // HTTPS with a scratch PKI's model-server identity; the slow connections then stop before or
  // halfway through their TLS handshake.
  bool tls = false;
};

// Nullopt when `stop` was raised mid-run; throws std::runtime_error when a request fails.
std::optional<nlohmann::json> RunServeBench(const ServeBenchOptions& opts,
                                            const std::atomic<bool>* stop);

}  // namespace ddq::bench
