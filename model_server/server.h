// The model server (docs/MODEL_SERVER.md): the snapshot store over HTTP.
//
//   GET    /healthz                        liveness (never needs the token)
//   GET    /metrics                        Prometheus text
//   GET    /v1/snapshots?offset=&limit=    a page of the listing, newest first (JSON)
//   GET    /v1/snapshots/{id}              the snapshot file; ETag, If-None-Match, Range
//   GET    /v1/snapshots/{id}/meta         one listing entry (JSON)
//   GET    /v1/snapshots/{id}/onnx         the Q-network as ONNX
//   POST   /v1/snapshots[?pin=1]           add a snapshot (body: the file)
//   POST   /v1/snapshots/{id}/pin          pin; DELETE the same path unpins
//
// {id} is "latest", "best", a store id or a SHA-256 (ValidSnapshotId). It binds 127.0.0.1 unless
// told otherwise; a bearer token, when set, guards every route but /healthz, and a push token
// guards the writes. Every refusal is a 4xx with a JSON {"error": "..."} that says why.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "core/config/host_address.h"
#include "model_server/store.h"

namespace ddq {

struct ModelServerOptions {
  std::string store_dir;
  // An address or a host name; a name is resolved once and one address bound (ChooseBindAddress).
  std::string host = "127.0.0.1";
  HostResolver resolve = SystemResolve;
  int port = 8470;            // 0: any free port (see ModelServer::port)
  std::string token;          // empty: reads need no token
  std::string push_token;     // empty: writes need `token` (or nothing, when that is empty too)
  std::string tls_cert_file;  // both set: HTTPS with this certificate and key (PEM)
  std::string tls_key_file;
  int threads = 32;  // one per keep-alive connection being served; more connections wait
  RetentionPolicy retention;
  size_t max_header_bytes = 16 << 10;  // all request headers together; more is a 431
  // Slow and idle clients (plain HTTP; model_server/front_door.h): a request's whole header
  // section must arrive within header_seconds (else 408), a kept-alive connection may be idle
  // idle_seconds, and at most per_address connections from one client address (and
  // max_connections in all) are open at once (else 503).
  double header_seconds = 10;
  double idle_seconds = 5;
  int per_address = 64;
  int max_connections = 4096;
  size_t max_body_bytes = SnapshotStore::kMaxSnapshotBytes;  // a larger push is a 413
  // false: no socket at all; requests come only through HandleRequestBytes (the fuzz target).
  bool listen = true;
};

// "" when a server may listen on `host` as configured, else why not, naming the fix. Beyond
// loopback (anything but 127.0.0.0/8, ::1 and "localhost") reads need a token (`read_token`),
// unless the operator said `allow_insecure` (then it is warned about).
std::string ExposureProblem(const std::string& host, bool read_token, bool allow_insecure);

class ModelServer {
 public:
  // Opens the store and binds the socket; throws (SnapshotError, std::runtime_error) with the
  // reason when either fails, e.g. the port is taken.
  explicit ModelServer(ModelServerOptions options);
  ~ModelServer();
  ModelServer(const ModelServer&) = delete;
  ModelServer& operator=(const ModelServer&) = delete;

  int port() const;
  // "http://127.0.0.1:8470" (or https://).
  std::string url() const;
  // Serves until Stop (from any thread).
  void Run();
  void Stop();

  SnapshotStore& store();

  // Answers one HTTP/1.1 request given as its raw bytes (request line, headers, body) through
  // the same routes, limits and handlers as a connection would, without a socket; returns the
  // raw response bytes. For the fuzz target (tests/fuzz) and tests; plain HTTP only.
  std::string HandleRequestBytes(const std::string& request);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ddq
