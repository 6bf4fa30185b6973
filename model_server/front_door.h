// The model server's connections before a request is served (docs/SECURITY.md, "Slow
// clients"). cpp-httplib gives each connection a worker thread from its accept to its close, and
// times each read on its own, so a client that sends its headers a line every few seconds, or
// says nothing on an open keep-alive connection, holds a thread as long as it likes: a few dozen
// of them stopped the server. Here a connection waiting for a request costs an epoll entry:
//   - one thread (the reactor) reads every connection's request headers, under a deadline for
//     the whole header section that trickling cannot extend (408, then closed), a size limit
//     (431), and an idle limit for a keep-alive connection with no next request (closed);
//   - a request whose headers are complete goes to a worker, which serves it (its body, the
//     handler, the response) and gives the connection back to the reactor for the next one;
//   - connections are capped per client address and in all (503, then closed), before any byte
//     is read.
// The served part is httplib's own request processing, handed a Stream over the connection.
// Over HTTPS the reactor runs the TLS handshake too, without blocking, inside the same header
// deadline: a client that trickles its handshake, or stops halfway through it, holds no thread.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace httplib {
class Stream;
}
struct ssl_ctx_st;  // OpenSSL's SSL_CTX

namespace ddq {

struct FrontDoorOptions {
  double header_seconds = 10;  // a request's whole header section, from its wait's start
  double idle_seconds = 5;     // a keep-alive connection with no byte of a next request
  double io_seconds = 10;      // each read or write while a request is served
  int per_address = 64;        // connections at once from one client address
  int max_connections = 4096;  // connections at once in all
  size_t max_header_bytes = 16 << 10;
  int workers = 32;  // requests served at once
  // Set: every connection is TLS with this context (ServerTlsContext); null: plain HTTP.
  std::shared_ptr<ssl_ctx_st> tls;
};

// A TLS server context from a PEM certificate chain and its private key (TLS 1.2 or later);
// throws std::runtime_error naming the file and OpenSSL's reason.
std::shared_ptr<ssl_ctx_st> ServerTlsContext(const std::string& cert_file,
                                             const std::string& key_file);

struct FrontDoorCounters {
  std::atomic<uint64_t> accepted{0};
  std::atomic<uint64_t> refused_per_address{0};  // 503: the address has per_address open
  std::atomic<uint64_t> refused_full{0};         // 503: max_connections open
  std::atomic<uint64_t> header_timeouts{0};      // 408: headers not complete in header_seconds
  std::atomic<uint64_t> idle_closed{0};          // keep-alive connections idle for idle_seconds
  std::atomic<uint64_t> headers_too_large{0};    // 431
  std::atomic<uint64_t> tls_failures{0};         // TLS handshakes that failed (closed)
  std::atomic<uint64_t> requests{0};             // handed to a worker
};

class FrontDoor {
 public:
  // Serves one request from `stream`, whose first bytes are a complete header section; sets
  // `*closed` when the connection must not be used again. `close` asks it to close after this
  // one (the server is stopping).
  using Serve = std::function<void(httplib::Stream& stream, bool close, bool* closed)>;

  FrontDoor(const FrontDoorOptions& options, Serve serve);
  ~FrontDoor();  // Stop()
  FrontDoor(const FrontDoor&) = delete;
  FrontDoor& operator=(const FrontDoor&) = delete;

  // An accepted socket: the door owns it from here (it is closed by the door).
  void Adopt(int fd);
  // Closes every connection that is waiting, lets the requests being served finish, and joins
  // the threads. Idempotent.
  void Stop();

  const FrontDoorCounters& counters() const;
  int open_connections() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ddq
