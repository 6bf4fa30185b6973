#include "model_server/front_door.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <httplib.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace ddq {
namespace {

using Clock = std::chrono::steady_clock;

Clock::time_point After(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// A connection between requests, or the request it carries to a worker.
struct Conn {
  int fd = -1;
  SSL* ssl = nullptr;       // over HTTPS; owned
  bool handshaken = false;  // the TLS handshake is done
  bool broken = false;      // TLS saw an error or the peer's close: no close_notify back
  uint32_t events = 0;      // what the reactor waits for (epoll), while it holds the connection
  std::string peer;         // the client's address
  int peer_port = 0;
  std::string buf;  // bytes read and not yet served (a header section, perhaps more)
  Clock::time_point deadline;
  bool idle = false;  // no byte yet of the next request on a kept-alive connection
  bool admitted = false;
};

// Why a non-blocking read or write of a connection did not go on.
enum class Io { kWaitRead, kWaitWrite, kClosed, kError };

Io TlsWhy(Conn& c, int r) {
  switch (SSL_get_error(c.ssl, r)) {
    case SSL_ERROR_WANT_READ:
      return Io::kWaitRead;
    case SSL_ERROR_WANT_WRITE:
      return Io::kWaitWrite;
    case SSL_ERROR_ZERO_RETURN:
      c.broken = true;
      return Io::kClosed;
    default:
      c.broken = true;
      return Io::kError;
  }
}

Io SocketWhy(ssize_t r, bool reading) {
  if (r == 0 && reading) return Io::kClosed;
  if (errno == EAGAIN || errno == EWOULDBLOCK) return reading ? Io::kWaitRead : Io::kWaitWrite;
  return Io::kError;
}

// Up to `n` bytes of the request stream (decrypted over TLS), without blocking: the count read,
// or 0 with `*io` saying why not.
size_t ReadSome(Conn& c, char* p, size_t n, Io* io) {
  for (;;) {
    if (c.ssl) {
      ERR_clear_error();
      const int r = SSL_read(c.ssl, p, int(std::min<size_t>(n, INT_MAX)));
      if (r > 0) return size_t(r);
      *io = TlsWhy(c, r);
      return 0;
    }
    const ssize_t r = ::recv(c.fd, p, n, MSG_DONTWAIT);
    if (r > 0) return size_t(r);
    if (r < 0 && errno == EINTR) continue;
    *io = SocketWhy(r, true);
    return 0;
  }
}

// Writes up to `n` bytes without blocking: the count written, or 0 with `*io` saying why not.
size_t WriteSome(Conn& c, const char* p, size_t n, Io* io) {
  for (;;) {
    if (c.ssl) {
      ERR_clear_error();
      const int r = SSL_write(c.ssl, p, int(std::min<size_t>(n, INT_MAX)));
      if (r > 0) return size_t(r);
      *io = TlsWhy(c, r);
      return 0;
    }
    const ssize_t r = ::send(c.fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (r > 0) return size_t(r);
    if (r < 0 && errno == EINTR) continue;
    *io = SocketWhy(r, false);
    return 0;
  }
}

bool Pending(const Conn& c) { return c.ssl && SSL_has_pending(c.ssl); }

// OpenSSL writes with write(2), whose SIGPIPE on a closed connection would end the process:
// the door's threads take EPIPE instead.
void BlockSigpipe() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

std::string OpenSslReason() {
  std::string out;
  for (unsigned long e = ERR_get_error(); e != 0; e = ERR_get_error()) {
    char text[256];
    ERR_error_string_n(e, text, sizeof text);
    out += out.empty() ? "" : "; ";
    out += text;
  }
  return out.empty() ? "no reason given" : out;
}

// What a refusal says before the connection is closed.
std::string Reply(int status, const char* reason, const std::string& why) {
  return "HTTP/1.1 " + std::to_string(status) + " " + reason +
         "\r\nContent-Type: text/plain\r\nConnection: close\r\nContent-Length: " +
         std::to_string(why.size() + 1) + "\r\n\r\n" + why + "\n";
}

bool HasHeaderEnd(const std::string& b) { return b.find("\r\n\r\n") != std::string::npos; }

// The numeric address (and port) `get` (getsockname or getpeername) says of `fd`; "" when it
// cannot.
std::string Address(int fd, int (*get)(int, sockaddr*, socklen_t*), int* port) {
  sockaddr_storage a{};
  socklen_t len = sizeof a;
  *port = 0;
  if (get(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) return "";
  char text[INET6_ADDRSTRLEN] = "";
  if (a.ss_family == AF_INET) {
    const auto* v4 = reinterpret_cast<const sockaddr_in*>(&a);
    ::inet_ntop(AF_INET, &v4->sin_addr, text, sizeof text);
    *port = ntohs(v4->sin_port);
  } else if (a.ss_family == AF_INET6) {
    const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&a);
    ::inet_ntop(AF_INET6, &v6->sin6_addr, text, sizeof text);
    *port = ntohs(v6->sin6_port);
  }
  return text;
}

// The served request's view of its connection: the bytes the reactor read first, then the
// socket, each wait bounded by io_seconds.
class ConnStream : public httplib::Stream {
 public:
  ConnStream(Conn& c, double io_seconds) : c_(c), io_ms_(int(io_seconds * 1000)) {}
  bool is_readable() const override {
    return pos_ < c_.buf.size() || Pending(c_) || Wait(POLLIN, 0);
  }
  bool is_writable() const override { return Wait(POLLOUT, io_ms_); }
  ssize_t read(char* ptr, size_t size) override {
    if (pos_ < c_.buf.size()) {
      const size_t n = std::min(size, c_.buf.size() - pos_);
      std::memcpy(ptr, c_.buf.data() + pos_, n);
      pos_ += n;
      return ssize_t(n);
    }
    for (;;) {
      Io io;
      const size_t n = ReadSome(c_, ptr, size, &io);
      if (n > 0) return ssize_t(n);
      if (io == Io::kClosed) return 0;
      if (io == Io::kError || !Wait(io == Io::kWaitRead ? POLLIN : POLLOUT, io_ms_)) return -1;
    }
  }
  ssize_t write(const char* ptr, size_t size) override {
    size_t done = 0;
    while (done < size) {
      Io io;
      const size_t n = WriteSome(c_, ptr + done, size - done, &io);
      done += n;
      if (n > 0) continue;
      if (io == Io::kClosed || io == Io::kError ||
          !Wait(io == Io::kWaitRead ? POLLIN : POLLOUT, io_ms_))
        return -1;
    }
    return ssize_t(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = c_.peer;
    port = c_.peer_port;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = Address(c_.fd, ::getsockname, &port);
  }
  socket_t socket() const override { return c_.fd; }
  // The bytes after the request just served (a pipelined next request's start).
  std::string Leftover() const { return c_.buf.substr(std::min(pos_, c_.buf.size())); }

 private:
  bool Wait(short what, int ms) const {
    pollfd p{c_.fd, what, 0};
    for (;;) {
      const int r = ::poll(&p, 1, ms);
      if (r < 0 && errno == EINTR) continue;
      return r > 0 && (p.revents & what);
    }
  }
  Conn& c_;
  int io_ms_;
  size_t pos_ = 0;
};

void PeerOf(Conn* c) { c->peer = Address(c->fd, ::getpeername, &c->peer_port); }

}  // namespace

struct FrontDoor::Impl {
  FrontDoorOptions o;
  Serve serve;
  FrontDoorCounters k;
  int ep = -1, wake = -1;
  std::atomic<bool> stopping{false};

  std::mutex mu;                             // guards everything below it
  std::vector<std::unique_ptr<Conn>> inbox;  // adopted, or given back by a worker
  std::map<std::string, int> per_address;    // admitted connections by client address
  int open = 0;
  std::deque<std::unique_ptr<Conn>> ready;  // complete headers, for a worker
  std::condition_variable work;
  bool workers_stop = false;

  std::unordered_map<int, std::unique_ptr<Conn>> waiting;  // the reactor's own
  std::thread reactor;
  std::vector<std::thread> workers;

  void Wake() {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake, &one, sizeof one);
  }

  // Closes `c` (after `reply`, best effort), and forgets it. Over TLS a reply needs the
  // handshake done: a connection refused or timed out before it is closed without one.
  void Close(std::unique_ptr<Conn> c, const std::string& reply = "") {
    const bool tls_open = c->ssl && c->handshaken && !c->broken;
    if (!reply.empty() && (!c->ssl || tls_open)) {
      Io io;
      WriteSome(*c, reply.data(), reply.size(), &io);
      if (tls_open) SSL_shutdown(c->ssl);
      // A close with unread input sends a reset, which can overtake the reply: say we are done,
      // and drop what the client had sent meanwhile.
      ::shutdown(c->fd, SHUT_WR);
      char sink[4096];
      for (int k = 0; k < 16 && ::recv(c->fd, sink, sizeof sink, MSG_DONTWAIT) > 0; ++k) {
      }
    } else if (tls_open) {
      SSL_shutdown(c->ssl);  // close_notify, best effort
    }
    if (c->ssl) SSL_free(c->ssl);
    ::close(c->fd);
    if (!c->admitted) return;
    const std::lock_guard<std::mutex> lock(mu);
    --open;
    if (--per_address[c->peer] <= 0) per_address.erase(c->peer);
  }

  // A new connection: refused over a cap, else waited on for its first request.
  void Admit(std::unique_ptr<Conn> c) {
    PeerOf(c.get());
    std::string refusal;
    {
      const std::lock_guard<std::mutex> lock(mu);
      if (open >= o.max_connections) {
        ++k.refused_full;
        refusal = Reply(503, "Service Unavailable",
                        "the model server has " + std::to_string(open) +
                            " connections open, its limit; try again later");
      } else if (per_address[c->peer] >= o.per_address) {
        ++k.refused_per_address;
        refusal = Reply(503, "Service Unavailable",
                        "too many connections from " + c->peer + " (" +
                            std::to_string(o.per_address) + " at once); close some first");
      } else {
        ++open, ++per_address[c->peer], c->admitted = true;
      }
      if (!c->admitted && per_address[c->peer] == 0) per_address.erase(c->peer);
    }
    // Over TLS a refusal cannot be said before a handshake, which a refused client is not owed.
    if (!c->admitted) return Close(std::move(c), o.tls ? "" : refusal);
    ++k.accepted;
    const int flags = ::fcntl(c->fd, F_GETFL);
    ::fcntl(c->fd, F_SETFL, flags | O_NONBLOCK);
    // Headers and body go out in separate writes: without this a small response waits for the
    // client's delayed ACK on every keep-alive request.
    const int one = 1;
    ::setsockopt(c->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    if (o.tls) {
      c->ssl = SSL_new(o.tls.get());
      if (!c->ssl) return Close(std::move(c));
      SSL_set_fd(c->ssl, c->fd);
      SSL_set_accept_state(c->ssl);
      SSL_set_mode(c->ssl, SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_ACCEPT_MOVING_WRITE_BUFFER);
    }
    // The handshake and the headers, both: trickling either cannot extend it.
    c->deadline = After(o.header_seconds);
    Watch(std::move(c));
  }

  // Waits on `c` for (the rest of) a request's headers, or hands it on if they are there.
  void Watch(std::unique_ptr<Conn> c) {
    if (HasHeaderEnd(c->buf)) return Hand(std::move(c));
    epoll_event ev{};
    ev.events = c->events = EPOLLIN | EPOLLRDHUP;
    ev.data.fd = c->fd;
    if (::epoll_ctl(ep, EPOLL_CTL_ADD, c->fd, &ev) != 0) return Close(std::move(c));
    const int fd = c->fd;
    const bool pending = Pending(*c);
    waiting[fd] = std::move(c);
    // Bytes TLS has already taken off the socket wake no epoll.
    if (pending) Readable(fd);
  }

  // Waits on `c` for what its last read or handshake step needs next.
  void Interest(Conn& c, Io io) {
    const uint32_t want = EPOLLIN | EPOLLRDHUP | (io == Io::kWaitWrite ? uint32_t(EPOLLOUT) : 0u);
    if (want == c.events) return;
    epoll_event ev{};
    ev.events = c.events = want;
    ev.data.fd = c.fd;
    ::epoll_ctl(ep, EPOLL_CTL_MOD, c.fd, &ev);
  }

  void Hand(std::unique_ptr<Conn> c) {
    {
      const std::lock_guard<std::mutex> lock(mu);
      ready.push_back(std::move(c));
    }
    work.notify_one();
  }

  void Readable(int fd) {
    auto it = waiting.find(fd);
    if (it == waiting.end()) return;
    Conn& c = *it->second;
    if (c.ssl && !c.handshaken) {
      ERR_clear_error();
      const int r = SSL_do_handshake(c.ssl);
      if (r != 1) {
        const Io io = TlsWhy(c, r);
        if (io == Io::kWaitRead || io == Io::kWaitWrite) return Interest(c, io);
        ++k.tls_failures;
        return Forget(fd);
      }
      c.handshaken = true;
    }
    char tmp[4096];
    Io io = Io::kWaitRead;
    for (;;) {
      const size_t n = ReadSome(c, tmp, sizeof tmp, &io);
      if (n == 0) break;
      if (c.idle) c.idle = false, c.deadline = After(o.header_seconds);
      c.buf.append(tmp, n);
      if (c.buf.size() > o.max_header_bytes) break;
    }
    const bool gone = io == Io::kClosed || io == Io::kError;
    const bool complete = HasHeaderEnd(c.buf);
    if (!complete && c.buf.size() > o.max_header_bytes) {
      ++k.headers_too_large;
      return Forget(fd, Reply(431, "Request Header Fields Too Large",
                              "the request's headers are over " +
                                  std::to_string(o.max_header_bytes) + " bytes"));
    }
    if (complete) {
      ::epoll_ctl(ep, EPOLL_CTL_DEL, fd, nullptr);
      std::unique_ptr<Conn> conn = std::move(it->second);
      waiting.erase(it);
      return Hand(std::move(conn));
    }
    if (gone) return Forget(fd);
    Interest(c, io);
  }

  void Forget(int fd, const std::string& reply = "") {
    auto it = waiting.find(fd);
    if (it == waiting.end()) return;
    ::epoll_ctl(ep, EPOLL_CTL_DEL, fd, nullptr);
    std::unique_ptr<Conn> c = std::move(it->second);
    waiting.erase(it);
    Close(std::move(c), reply);
  }

  void Expire() {
    const auto now = Clock::now();
    std::vector<int> late;
    for (const auto& [fd, c] : waiting)
      if (c->deadline <= now) late.push_back(fd);
    for (int fd : late) {
      if (waiting[fd]->idle) {
        ++k.idle_closed;
        Forget(fd);
      } else {
        ++k.header_timeouts;
        Forget(fd, Reply(408, "Request Timeout",
                         "the request's headers did not arrive whole within " +
                             std::to_string(int(o.header_seconds)) + " s"));
      }
    }
  }

  void RunReactor() {
    epoll_event events[256];
    while (!stopping.load()) {
      const int n = ::epoll_wait(ep, events, 256, 100);
      for (int i = 0; i < n; ++i) {
        const int fd = events[i].data.fd;
        if (fd == wake) {
          uint64_t v;
          [[maybe_unused]] const ssize_t r = ::read(wake, &v, sizeof v);
          continue;
        }
        Readable(fd);
      }
      std::vector<std::unique_ptr<Conn>> in;
      {
        const std::lock_guard<std::mutex> lock(mu);
        in.swap(inbox);
      }
      for (auto& c : in) {
        if (!c->admitted) {
          Admit(std::move(c));
        } else {
          c->idle = c->buf.empty();
          c->deadline = After(c->idle ? o.idle_seconds : o.header_seconds);
          Watch(std::move(c));
        }
      }
      Expire();
    }
    std::vector<int> fds;
    for (const auto& [fd, c] : waiting) fds.push_back(fd);
    for (int fd : fds) Forget(fd);
  }

  // Serves the request in `c`, and the next ones while they arrive whole within
  // kLingerSeconds of the last answer (a keep-alive client's next request usually comes at
  // once: handing it back and forth through the reactor would cost two thread switches a
  // request). False when the connection is done with; else `c` waits on the reactor again.
  static constexpr double kLingerSeconds = 0.002;
  bool ServeWhileReady(Conn& c) {
    for (;;) {
      ++k.requests;
      bool closed = false;
      std::string rest;
      {
        ConnStream stream(c, o.io_seconds);
        try {
          serve(stream, stopping.load(), &closed);
        } catch (const std::exception&) {
          closed = true;
        }
        rest = stream.Leftover();
      }
      c.buf = std::move(rest);
      if (closed || stopping.load()) return false;
      // A worker is held at most kLingerSeconds for a next request, however it trickles.
      const auto until = After(kLingerSeconds);
      while (!HasHeaderEnd(c.buf) && c.buf.size() <= o.max_header_bytes) {
        char tmp[4096];
        Io io;
        const size_t n = ReadSome(c, tmp, sizeof tmp, &io);
        if (n > 0) {
          c.buf.append(tmp, n);
          continue;
        }
        if (io == Io::kClosed || io == Io::kError) return false;
        const int ms = int(
            std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count());
        pollfd p{c.fd, short(io == Io::kWaitWrite ? POLLOUT : POLLIN), 0};
        if (ms <= 0 || ::poll(&p, 1, ms) <= 0) break;
      }
      if (!HasHeaderEnd(c.buf)) return true;
    }
  }

  void RunWorker() {
    for (;;) {
      std::unique_ptr<Conn> c;
      {
        std::unique_lock<std::mutex> lock(mu);
        work.wait(lock, [&] { return workers_stop || !ready.empty(); });
        if (ready.empty()) return;
        c = std::move(ready.front());
        ready.pop_front();
      }
      if (stopping.load() || !ServeWhileReady(*c)) {
        Close(std::move(c));
        continue;
      }
      {
        const std::lock_guard<std::mutex> lock(mu);
        inbox.push_back(std::move(c));
      }
      Wake();
    }
  }
};

FrontDoor::FrontDoor(const FrontDoorOptions& options, Serve serve)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.o = options;
  m.serve = std::move(serve);
  m.ep = ::epoll_create1(EPOLL_CLOEXEC);
  m.wake = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (m.ep < 0 || m.wake < 0)
    throw std::runtime_error(std::string("front door: epoll/eventfd: ") + std::strerror(errno));
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = m.wake;
  ::epoll_ctl(m.ep, EPOLL_CTL_ADD, m.wake, &ev);
  m.reactor = std::thread([&m] {
    BlockSigpipe();
    m.RunReactor();
  });
  for (int i = 0; i < std::max(1, m.o.workers); ++i)
    m.workers.emplace_back([&m] {
      BlockSigpipe();
      m.RunWorker();
    });
}

FrontDoor::~FrontDoor() { Stop(); }

std::shared_ptr<ssl_ctx_st> ServerTlsContext(const std::string& cert_file,
                                             const std::string& key_file) {
  ERR_clear_error();
  std::shared_ptr<ssl_ctx_st> ctx(SSL_CTX_new(TLS_server_method()), SSL_CTX_free);
  if (!ctx) throw std::runtime_error("TLS: cannot make a server context: " + OpenSslReason());
  SSL_CTX_set_min_proto_version(ctx.get(), TLS1_2_VERSION);
  SSL_CTX_set_options(ctx.get(), SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION);
  if (SSL_CTX_use_certificate_chain_file(ctx.get(), cert_file.c_str()) != 1)
    throw std::runtime_error("cannot load the TLS certificate '" + cert_file +
                             "' (a PEM certificate chain): " + OpenSslReason());
  if (SSL_CTX_use_PrivateKey_file(ctx.get(), key_file.c_str(), SSL_FILETYPE_PEM) != 1)
    throw std::runtime_error("cannot load the TLS key '" + key_file +
                             "' (a PEM private key): " + OpenSslReason());
  if (SSL_CTX_check_private_key(ctx.get()) != 1)
    throw std::runtime_error("the TLS key '" + key_file + "' is not the key of the certificate '" +
                             cert_file + "': " + OpenSslReason());
  return ctx;
}

void FrontDoor::Adopt(int fd) {
  Impl& m = *impl_;
  auto c = std::make_unique<Conn>();
  c->fd = fd;
  if (m.stopping.load()) return m.Close(std::move(c));
  {
    const std::lock_guard<std::mutex> lock(m.mu);
    m.inbox.push_back(std::move(c));
  }
  m.Wake();
}

void FrontDoor::Stop() {
  Impl& m = *impl_;
  if (m.stopping.exchange(true)) return;
  m.Wake();
  m.reactor.join();
  {
    const std::lock_guard<std::mutex> lock(m.mu);
    m.workers_stop = true;
  }
  m.work.notify_all();
  for (std::thread& t : m.workers) t.join();
  // What a worker gave back after the reactor had gone.
  std::vector<std::unique_ptr<Conn>> left;
  {
    const std::lock_guard<std::mutex> lock(m.mu);
    left.swap(m.inbox);
  }
  for (auto& c : left) m.Close(std::move(c));
  ::close(m.ep);
  ::close(m.wake);
}

const FrontDoorCounters& FrontDoor::counters() const { return impl_->k; }

int FrontDoor::open_connections() const {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->open;
}

}  // namespace ddq
