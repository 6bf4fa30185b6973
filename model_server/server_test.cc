// The model server's request handling without a socket (ModelServer::HandleRequestBytes, what
// tests/fuzz's fuzz_http drives), and the regressions that fuzzer found.
#include "model_server/server.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <filesystem>
#include <thread>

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
