// The model server's request handling without a socket (ModelServer::HandleRequestBytes, what
// tests/fuzz's fuzz_http drives), and the regressions that fuzzer found.
#include "model_server/server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>
#include <thread>
#include <vector>

#include "core/security/pki.h"
#include "model_server/test_snapshots.h"
#include "tests/fake_hosts.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

class ServerBytes : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::OwnedDir("server_bytes");
    ModelServerOptions o;
    o.store_dir = dir_ + "/store";
    o.listen = false;
    server_ = std::make_unique<ModelServer>(o);
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  std::string Get(const std::string& target) {
    return server_->HandleRequestBytes("GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  }
  std::string dir_;
  std::unique_ptr<ModelServer> server_;
};

TEST_F(ServerBytes, AnswersWithoutASocket) {
  const std::string r = Get("/healthz");
  EXPECT_EQ(r.rfind("HTTP/1.1 200", 0), 0u) << r;
  EXPECT_NE(r.find("\"status\":\"ok\""), std::string::npos) << r;
}

// Regression (fuzz_http): the 404 for a path with a byte that is not UTF-8 threw
// nlohmann::json's type_error out of the error handler, which ended the whole server: one
// unauthenticated GET took it down. Each place that echoes request text is covered.
TEST_F(ServerBytes, RequestTextThatIsNotUtf8GetsARefusalNotACrash) {
  std::string r =
      Get("/v1/snaps/m\xa2\xa2"
          "eta");
  EXPECT_EQ(r.rfind("HTTP/1.1 404", 0), 0u) << r;
  EXPECT_NE(r.find("no route GET /v1/snaps/m\xef\xbf\xbd"), std::string::npos) << r;
  r = Get("/v1/snapshots/\xa2/meta");
  EXPECT_EQ(r.rfind("HTTP/1.1 400", 0), 0u) << r;
  r = Get("/v1/snapshots?\xa2=1");
  EXPECT_EQ(r.rfind("HTTP/1.1 400", 0), 0u) << r;
}

// Regression: httplib cut the Range out of error bodies too, so a resuming pull (bytes=N-) of a
// snapshot retention had dropped got its 404 sliced, or, past the body's end, an empty 416.
TEST_F(ServerBytes, AnErrorToARangeRequestGoesOutWhole) {
  for (const char* range : {"bytes=5-", "bytes=30000-"}) {
    const std::string r = server_->HandleRequestBytes(
        std::string("GET /v1/snapshots/99 HTTP/1.1\r\nHost: 127.0.0.1\r\nRange: ") + range +
        "\r\n\r\n");
    EXPECT_EQ(r.rfind("HTTP/1.1 404", 0), 0u) << range << ": " << r;
    EXPECT_NE(r.find("{\"error\":\"no snapshot 99\"}"), std::string::npos) << range << ": " << r;
    EXPECT_EQ(r.find("Content-Range"), std::string::npos) << range << ": " << r;
  }
}

// httplib's default socket options include SO_REUSEPORT, with which a second server bound the
// same fixed port and took half the connections.
TEST(ServerPort, ASecondServerCannotBindATakenPort) {
  testing::TempTree tree("server_port");
  const std::string& dir = tree.path();
  ModelServerOptions o;
  o.store_dir = dir + "/a";
  o.port = 0;
  ModelServer first(o);
  ASSERT_GT(first.port(), 0);
  o.store_dir = dir + "/b";
  o.port = first.port();
  try {
    ModelServer second(o);
    ADD_FAILURE() << "a second server bound port " << o.port;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(o.port)), std::string::npos) << e.what();
  }
}

// A name that resolves to ::1 first (Debian's stock /etc/hosts for localhost) is served on its
// IPv4 address, and the URL the server advertises names that address.
TEST(ServerPort, ANameIsBoundOnceAndItsUrlNamesTheAddressBound) {
  testing::TempTree dir("ddq-server-name");
  ModelServerOptions o;
  o.store_dir = dir.path() + "/a";
  o.port = 0;
  o.host = "localhost";
  o.resolve = testing::StockDebianHosts();
  ModelServer server(o);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()));
  std::thread run([&] { server.Run(); });
  httplib::Client http("127.0.0.1", server.port());
  http.set_connection_timeout(5, 0);
  const auto r = http.Get("/healthz");
  server.Stop();
  run.join();
  ASSERT_TRUE(r) << httplib::to_string(r.error());
  EXPECT_EQ(r->status, 200);

  o.host = "no-such-host.invalid";
  try {
    ModelServer unknown(o);
    ADD_FAILURE() << "served on an unknown name";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(),
                 "model server: host name 'no-such-host.invalid' does not resolve (Name or "
                 "service not known)");
  }
}

// This machine's own resolver (and Debian's stock /etc/hosts, under tests/stock_hosts_test.sh):
// the URL's host is served.
TEST(ServerPort, LocalhostIsServedWhereItsUrlSays) {
  std::string error;
  if (SystemResolve("localhost", &error).empty())
    GTEST_SKIP() << "'localhost' does not resolve on this machine: " << error;
  testing::TempTree dir("ddq-server-localhost");
  ModelServerOptions o;
  o.store_dir = dir.path() + "/a";
  o.port = 0;
  o.host = "localhost";
  ModelServer server(o);
  std::thread run([&] { server.Run(); });
  // The URL it advertises, and, where localhost has an IPv4 address, that address: a server
  // that bound the first address of Debian's stock /etc/hosts listened on ::1 alone.
  std::vector<std::string> urls = {server.url()};
  for (const std::string& a : SystemResolve("localhost", &error))
    if (IsIpv4Literal(a)) urls.push_back("http://" + HostPort(a, server.port()));
  for (const std::string& url : urls) {
    httplib::Client http(url);
    http.set_connection_timeout(5, 0);
    const auto r = http.Get("/healthz");
    EXPECT_TRUE(r && r->status == 200) << url << ": " << httplib::to_string(r.error());
  }
  server.Stop();
  run.join();
}

}  // namespace
}  // namespace ddq

namespace ddq {
namespace {

// Beyond loopback a server needs a read token, or the operator's explicit --allow-insecure.
TEST(ServerExposure, BeyondLoopbackNeedsATokenOrAnExplicitOptOut) {
  for (const char* loopback : {"127.0.0.1", "127.8.0.2", "::1", "localhost"})
    EXPECT_EQ(ExposureProblem(loopback, false, false), "") << loopback;
  for (const char* open : {"0.0.0.0", "198.51.100.7", "::", "models.lab", "128.0.0.1"}) {
    const std::string why = ExposureProblem(open, false, false);
    EXPECT_NE(why.find(std::string("--listen ") + open + " is beyond loopback"), std::string::npos)
        << why;
    EXPECT_NE(why.find("--token-file"), std::string::npos) << why;
    EXPECT_NE(why.find("--allow-insecure"), std::string::npos) << why;
    EXPECT_EQ(ExposureProblem(open, true, false), "") << open;
    EXPECT_EQ(ExposureProblem(open, false, true), "") << open;
  }
}

}  // namespace
}  // namespace ddq

namespace ddq {
namespace {

#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define DDQ_TEST_TSAN 1
#endif
#endif
#if defined(DDQ_ASAN) || defined(DDQ_TEST_TSAN)
constexpr double kSlow = 4.0;  // the sanitizer trees run several times slower
#else
constexpr double kSlow = 1.0;
#endif

// Runs `f` when the scope ends, however it ends (a failed ASSERT returns early).
struct OnExit {
  std::function<void()> f;
  ~OnExit() { f(); }
};

// A TCP connection to 127.0.0.1:`port` from the loopback address `source` (127.0.0.0/8 is all
// this host's, so a test can be many clients); -1 when it cannot be made.
int ConnectFrom(const std::string& source, int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in from{};
  from.sin_family = AF_INET;
  ::inet_pton(AF_INET, source.c_str(), &from.sin_addr);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(uint16_t(port));
  ::inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&from), sizeof from) != 0 ||
      ::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// What the server sent on `fd` within `seconds` ("" if nothing), and whether it closed.
std::string ReadFor(int fd, double seconds, bool* closed) {
  std::string got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  *closed = false;
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    char buf[1024];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      *closed = true;
      break;
    }
    got.append(buf, size_t(n));
  }
  return got;
}

// Slow and idle clients (docs/SECURITY.md, "Slow clients"): 1,000 connections from 20 client
// addresses, half of them idle and half sending their headers a line a second, do not keep the
// server from answering /healthz and a download from another address, each within 2 s. The
// tricklers are answered 408 and closed at the header deadline (3 s here), however often they
// send; a client address over its cap is answered 503 at once. Bounded: about 8 s.
TEST(ServerSlowClients, HealthzAndDownloadsAnswerWith1000SlowOrIdleConnectionsOpen) {
  rlimit lim{};
  ::getrlimit(RLIMIT_NOFILE, &lim);
  const rlim_t want = std::min<rlim_t>(lim.rlim_max, 8192);
  if (lim.rlim_cur < want) {
    lim.rlim_cur = want;
    ::setrlimit(RLIMIT_NOFILE, &lim);
  }
  if (want < 2200) GTEST_SKIP() << "the open-file limit (" << want << ") is below 2,200";
  testing::TempTree dir("ddq-server-slow");
  ModelServerOptions o;
  o.store_dir = dir.path() + "/store";
  o.port = 0;
  o.threads = 4;
  o.header_seconds = 3 * kSlow;
  o.per_address = 60;
  ModelServer server(o);
  const std::string id =
      std::to_string(server.store().Add(testing::MakeSnapshot(1, 0.5), "test").snapshot.id);
  std::thread run([&] { server.Run(); });
  const int port = server.port();

  // 20 addresses x 50: even ones idle, odd ones trickling.
  std::vector<int> idle, trickle;
  for (int a = 0; a < 20; ++a)
    for (int k = 0; k < 50; ++k) {
      const int fd = ConnectFrom("127.0.0." + std::to_string(10 + a), port);
      ASSERT_GE(fd, 0) << "connection " << a << "/" << k << ": " << std::strerror(errno);
      (k % 2 ? trickle : idle).push_back(fd);
    }
  const auto made = std::chrono::steady_clock::now();
  for (int fd : trickle) ::send(fd, "GET /healthz HTTP/1.1\r\n", 23, MSG_NOSIGNAL);
  std::atomic<bool> done{false};
  std::thread trickler([&] {  // a header line a second to each, for at most 8 s
    for (int s = 0; s < int(8 * kSlow) && !done.load(); ++s) {
      for (int fd : trickle) ::send(fd, "X-Slow: 1\r\n", 11, MSG_NOSIGNAL);
      for (int t = 0; t < 10 && !done.load(); ++t)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // From another address, while all 1,000 are open.
  httplib::Client http("http://127.0.0.1:" + std::to_string(port));
  http.set_connection_timeout(time_t(2 * kSlow), 0);
  http.set_read_timeout(time_t(2 * kSlow), 0);
  for (int k = 0; k < 10; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = http.Get("/healthz");
    ASSERT_TRUE(r && r->status == 200) << "probe " << k << ": " << httplib::to_string(r.error());
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              2.0 * kSlow);
  }
  const auto got = http.Get("/v1/snapshots/" + id);
  ASSERT_TRUE(got && got->status == 200) << httplib::to_string(got.error());
  EXPECT_EQ(got->body, testing::MakeSnapshot(1, 0.5));
  EXPECT_EQ(server.store().size(), 1u);

  // A client address over its cap: refused at once, and told why.
  std::vector<int> extra;
  for (int k = 0; k < 60; ++k) extra.push_back(ConnectFrom("127.0.0.99", port));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const int over = ConnectFrom("127.0.0.99", port);
  ASSERT_GE(over, 0);
  bool closed = false;
  const std::string refusal = ReadFor(over, 2 * kSlow, &closed);
  EXPECT_NE(refusal.find("HTTP/1.1 503"), std::string::npos) << refusal;
  EXPECT_NE(refusal.find("too many connections from 127.0.0.99"), std::string::npos) << refusal;
  EXPECT_TRUE(closed);

  // The tricklers kept sending, and still met the deadline: 408, then closed.
  // (A client whose next line crosses the close may get a reset in place of the reply.)
  // Each is waited for until 3 s after the last connection was made, and 2 s more (a
  // connection the kernel held in its backlog was accepted, and its clock started, later).
  int cut = 0, told = 0;
  const auto until = made + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(5 * kSlow));
  for (int fd : trickle) {
    const double left =
        std::chrono::duration<double>(until - std::chrono::steady_clock::now()).count();
    const std::string r = ReadFor(fd, std::max(0.05, left), &closed);
    cut += closed;
    told += r.find("HTTP/1.1 408 Request Timeout") != std::string::npos;
  }
  done = true;
  trickler.join();
  EXPECT_EQ(cut, int(trickle.size())) << "tricklers left open past the header deadline";
  EXPECT_GE(told, int(trickle.size()) * 9 / 10) << "tricklers told 408";
  const std::string metrics = http.Get("/metrics")->body;
  // Every trickler, and the idle ones whose 3 s have passed too (a connection that says
  // nothing is held to the same deadline).
  const std::string key = "ddq_model_server_connections_closed_total{reason=\"header_timeout\"} ";
  const size_t at = metrics.find(key);
  ASSERT_NE(at, std::string::npos) << metrics;
  EXPECT_GE(std::stoul(metrics.substr(at + key.size())), trickle.size()) << metrics;
  EXPECT_NE(metrics.find("ddq_model_server_connections_closed_total{reason=\"per_address\"} 1"),
            std::string::npos)
      << metrics;
  for (const auto* v : {&idle, &trickle, &extra})
    for (int fd : *v) ::close(fd);
  ::close(over);
  server.Stop();
  run.join();
}

// The same over HTTPS, where the reactor runs each TLS handshake too: 300 connections from 10
// addresses, a third silent before any handshake, a third stopped halfway through a ClientHello,
// a third through the handshake and trickling their headers, on a server with 4 worker threads
// (a thread for each connection, as httplib's own HTTPS server gives, would all be held). A
// client from another address is answered within 2 s; every slow one is closed at the header
// deadline, which a handshake does not extend, and those with a handshake are told 408 inside
// TLS. Bounded: about 6 s.
TEST(ServerSlowClients, OverHttpsStalledHandshakesAndTricklersHoldNoThread) {
  testing::TempTree dir("ddq-server-slow-tls");
  pki::InitPki(dir.path() + "/pki", pki::PkiOptions{});
  const std::string ca = dir.path() + "/pki/ca.cert.pem";
  ModelServerOptions o;
  o.store_dir = dir.path() + "/store";
  o.port = 0;
  o.threads = 4;
  o.header_seconds = 3 * kSlow;
  o.per_address = 40;
  o.tls_cert_file = dir.path() + "/pki/model-server.cert.pem";
  o.tls_key_file = dir.path() + "/pki/model-server.key.pem";
  ModelServer server(o);
  const std::string id =
      std::to_string(server.store().Add(testing::MakeSnapshot(1, 0.5), "test").snapshot.id);
  std::thread run([&] { server.Run(); });
  const OnExit stop_server{[&] {
    server.Stop();
    run.join();
  }};
  const int port = server.port();

  std::unique_ptr<SSL_CTX, decltype(&SSL_CTX_free)> ctx(SSL_CTX_new(TLS_client_method()),
                                                        SSL_CTX_free);
  ASSERT_TRUE(ctx);
  ASSERT_EQ(SSL_CTX_load_verify_locations(ctx.get(), ca.c_str(), nullptr), 1);
  SSL_CTX_set_verify(ctx.get(), SSL_VERIFY_PEER, nullptr);
  std::vector<int> silent, half;
  std::vector<std::pair<int, SSL*>> trickle;
  const OnExit close_clients{[&] {
    for (const auto* v : {&silent, &half})
      for (int fd : *v) ::close(fd);
    for (const auto& [fd, ssl] : trickle) {
      SSL_free(ssl);
      ::close(fd);
    }
  }};
  // A TLS record header that promises a 512-byte handshake message, and 5 bytes of it.
  const char partial_hello[] = "\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03";
  for (int a = 0; a < 10; ++a)
    for (int k = 0; k < 30; ++k) {
      const int fd = ConnectFrom("127.0.0." + std::to_string(10 + a), port);
      ASSERT_GE(fd, 0) << "connection " << a << "/" << k << ": " << std::strerror(errno);
      if (k % 3 == 0) {
        silent.push_back(fd);
      } else if (k % 3 == 1) {
        ::send(fd, partial_hello, sizeof partial_hello - 1, MSG_NOSIGNAL);
        half.push_back(fd);
      } else {
        // A handshake the server does not answer fails the test rather than hangs it.
        const timeval wait{time_t(2 * kSlow), 0};
        ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
        SSL* ssl = SSL_new(ctx.get());
        SSL_set_fd(ssl, fd);
        trickle.emplace_back(fd, ssl);
        ASSERT_EQ(SSL_connect(ssl), 1) << "handshake " << a << "/" << k << " not answered";
        SSL_write(ssl, "GET /healthz HTTP/1.1\r\n", 23);
      }
    }
  const auto made = std::chrono::steady_clock::now();
  std::atomic<bool> done{false};
  std::thread trickler([&] {  // a header line a second to each, for at most 8 s
    for (int s = 0; s < int(8 * kSlow) && !done.load(); ++s) {
      for (const auto& [fd, ssl] : trickle) SSL_write(ssl, "X-Slow: 1\r\n", 11);
      for (int t = 0; t < 10 && !done.load(); ++t)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  const OnExit stop_trickler{[&] {
    done = true;
    trickler.join();
  }};
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  httplib::SSLClient https("127.0.0.1", port);
  https.set_ca_cert_path(ca.c_str());
  https.enable_server_certificate_verification(true);
  https.set_connection_timeout(time_t(2 * kSlow), 0);
  https.set_read_timeout(time_t(2 * kSlow), 0);
  for (int k = 0; k < 5; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = https.Get("/healthz");
    ASSERT_TRUE(r && r->status == 200) << "probe " << k << ": " << httplib::to_string(r.error());
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              2.0 * kSlow);
  }
  const auto got = https.Get("/v1/snapshots/" + id);
  ASSERT_TRUE(got && got->status == 200) << httplib::to_string(got.error());
  EXPECT_EQ(got->body, testing::MakeSnapshot(1, 0.5));

  // By the deadline (and 2 s for the backlog), every slow connection is closed.
  const auto until = made + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(5 * kSlow));
  const auto left = [&] {
    return std::max(
        0.05, std::chrono::duration<double>(until - std::chrono::steady_clock::now()).count());
  };
  int cut = 0;
  bool closed = false;
  for (const auto* v : {&silent, &half}) {
    for (int fd : *v) {
      const std::string r = ReadFor(fd, left(), &closed);
      cut += closed;
      EXPECT_EQ(r.find("HTTP/1.1"), std::string::npos) << "plain text on a TLS port: " << r;
    }
  }
  EXPECT_EQ(cut, int(silent.size() + half.size())) << "stalled handshakes left open";
  int told = 0, tls_cut = 0;
  for (const auto& [fd, ssl] : trickle) {
    std::string r;
    for (;;) {
      pollfd p{fd, POLLIN, 0};
      if (!SSL_has_pending(ssl) && ::poll(&p, 1, int(left() * 1000)) <= 0) break;
      char buf[1024];
      const int n = SSL_read(ssl, buf, sizeof buf);
      if (n <= 0) {
        ++tls_cut;
        break;
      }
      r.append(buf, size_t(n));
    }
    told += r.find("HTTP/1.1 408 Request Timeout") != std::string::npos;
  }
  EXPECT_EQ(tls_cut, int(trickle.size())) << "tricklers left open past the header deadline";
  EXPECT_GE(told, int(trickle.size()) * 9 / 10) << "tricklers told 408";
  const std::string metrics = https.Get("/metrics")->body;
  const std::string key = "ddq_model_server_connections_closed_total{reason=\"header_timeout\"} ";
  const size_t at = metrics.find(key);
  ASSERT_NE(at, std::string::npos) << metrics;
  EXPECT_GE(std::stoul(metrics.substr(at + key.size())), 300u) << metrics;
}

}  // namespace
}  // namespace ddq
