#include "core/metrics/metrics.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <thread>

#include "tests/fake_hosts.h"
#include "tests/temp_tree.h"

namespace ddq::metrics {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) { return testing::OwnedDir(name); }

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream f(path);
  return nlohmann::json::parse(f);
}

TEST(MetricsText, WritesHelpAndTypeOncePerFamilyAndEscapesLabels) {
  MetricsText t;
  t.Counter("ddq_x_total", "Things.\nCounted \\ here.", 3, {{"reason", "stale"}});
  t.Counter("ddq_x_total", "Things.", 4, {{"reason", "a\"b\\c\nd"}});
  t.Gauge("ddq_y", "A level.", std::numeric_limits<double>::quiet_NaN());
  t.Gauge("ddq_z", "Another.", -std::numeric_limits<double>::infinity());
  t.Gauge("ddq_w", "Big.", 123456789012.0);
  EXPECT_EQ(t.str(),
            "# HELP ddq_x_total Things.\\nCounted \\\\ here.\n"
            "# TYPE ddq_x_total counter\n"
            "ddq_x_total{reason=\"stale\"} 3\n"
            "ddq_x_total{reason=\"a\\\"b\\\\c\\nd\"} 4\n"
            "# HELP ddq_y A level.\n# TYPE ddq_y gauge\nddq_y NaN\n"
            "# HELP ddq_z Another.\n# TYPE ddq_z gauge\nddq_z -Inf\n"
            "# HELP ddq_w Big.\n# TYPE ddq_w gauge\nddq_w 123456789012\n");
}

TEST(MetricsServer, ServesTheNewestPageOnLoopbackAndRefusesATakenPort) {
  MetricsServer server("127.0.0.1", 0);
  ASSERT_GT(server.port(), 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()) + "/metrics");
  httplib::Client http("127.0.0.1", server.port());
  auto r = http.Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "");
  server.Set("a 1\n");
  server.Set("a 2\n");
  r = http.Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, "a 2\n");
  EXPECT_NE(r->get_header_value("Content-Type").find("version=0.0.4"), std::string::npos);
  r = http.Get("/other");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  try {
    MetricsServer again("127.0.0.1", server.port());
    FAIL() << "a second server bound the same port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(server.port())),
              std::string::npos)
        << e.what();
  }
}

// Whether this machine can bind the IPv6 loopback (a container may have IPv6 turned off).
bool HasIpv6Loopback() {
  const int fd = ::socket(AF_INET6, SOCK_STREAM, 0);
  if (fd < 0) return false;
  sockaddr_in6 a{};
  a.sin6_family = AF_INET6;
  a.sin6_addr = in6addr_loopback;
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  ::close(fd);
  return ok;
}

// GET `path` from `host`:`port` with a 5 s connection timeout; the body, or a test failure
// that names the address and httplib's error.
std::string Page(const std::string& host, int port, const std::string& path = "/metrics") {
  httplib::Client http(host, port);
  http.set_connection_timeout(5, 0);
  const auto r = http.Get(path);
  if (!r) {
    ADD_FAILURE() << "GET " << host << ":" << port << path << ": " << httplib::to_string(r.error());
    return "";
  }
  EXPECT_EQ(r->status, 200) << host << ":" << port << path;
  return r->body;
}

TEST(MetricsServer, ANameThatResolvesToIpv6FirstIsServedOnTheIpv4AddressItAdvertises) {
  MetricsServer server("localhost", 0, testing::StockDebianHosts());
  EXPECT_EQ(server.target(), "127.0.0.1:" + std::to_string(server.port()));
  server.Set("b 1\n");
  EXPECT_EQ(Page("127.0.0.1", server.port()), "b 1\n");
}

TEST(MetricsServer, AnIpv6OnlyNameIsServedOnIpv6) {
  if (!HasIpv6Loopback()) GTEST_SKIP() << "this machine cannot bind the IPv6 loopback ::1";
  MetricsServer server("ip6-localhost", 0, testing::StockDebianHosts());
  EXPECT_EQ(server.target(), "[::1]:" + std::to_string(server.port()));
  EXPECT_EQ(server.url(), "http://[::1]:" + std::to_string(server.port()) + "/metrics");
  server.Set("c 2\n");
  EXPECT_EQ(Page("::1", server.port()), "c 2\n");
}

TEST(MetricsServer, AnUnknownNameIsAnErrorNamingIt) {
  try {
    MetricsServer server("no-such-host.invalid", 0, testing::StockDebianHosts());
    FAIL() << "served on an unknown name";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'no-such-host.invalid' does not resolve"),
              std::string::npos)
        << e.what();
  }
}

// With this machine's own resolver (run again under Debian's stock /etc/hosts by
// tests/stock_hosts_test.sh): what target() names is served, and so is the name itself for a
// client that tries each of its addresses.
TEST(MetricsServer, LocalhostIsServedWhereItsTargetSays) {
  std::string error;
  if (SystemResolve("localhost", &error).empty())
    GTEST_SKIP() << "'localhost' does not resolve on this machine: " << error;
  MetricsServer server("localhost", 0);
  server.Set("d 3\n");
  const std::string target = server.target();
  const size_t colon = target.rfind(':');
  std::string host = target.substr(0, colon);
  if (host.front() == '[') host = host.substr(1, host.size() - 2);
  std::vector<std::string> dials = {host, "localhost"};
  // A name that has an IPv4 address is served on it, so a client told 127.0.0.1 reaches it too
  // (with Debian's stock /etc/hosts, a server that bound the first address got ::1).
  for (const std::string& a : SystemResolve("localhost", &error))
    if (IsIpv4Literal(a)) dials.push_back(a);
  for (const std::string& dial : dials) EXPECT_EQ(Page(dial, server.port()), "d 3\n");
}

TEST(Endpoints, ConcurrentRegistrationsLoseNoEntry) {
  const std::string file = TempDir("ddq-endpoints") + "/run/endpoints.json";
  constexpr int kThreads = 8, kRounds = 20;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (int r = 0; r < kRounds; ++r)
        RegisterEndpoint(file, "actor-" + std::to_string(t), "actor",
                         "127.0.0.1:" + std::to_string(9000 + t * 100 + r));
    });
  for (auto& th : threads) th.join();
  const nlohmann::json j = ReadJson(file);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), size_t(kThreads));
  for (const auto& g : j) {
    const std::string name = g["labels"]["name"];
    const int t = std::stoi(name.substr(6));
    EXPECT_EQ(g["targets"][0], "127.0.0.1:" + std::to_string(9000 + t * 100 + kRounds - 1));
    EXPECT_EQ(g["labels"]["role"], "actor");
    EXPECT_EQ(g["labels"]["job"], "ddq");
  }
  UnregisterEndpoint(file, "actor-3");
  UnregisterEndpoint(file, "actor-99");
  EXPECT_EQ(ReadJson(file).size(), size_t(kThreads - 1));
}

TEST(Endpoints, ACorruptFileIsReplacedAndAListedServerUnlistsItself) {
  const std::string file = TempDir("ddq-endpoints-bad") + "/endpoints.json";
  std::ofstream(file) << "{not json";
  {
    ListedServer listed("127.0.0.1", 0, file, "learner", "learner");
    const nlohmann::json j = ReadJson(file);
    ASSERT_EQ(j.size(), 1u);
    EXPECT_EQ(j[0]["targets"][0], listed.server().target());
    EXPECT_EQ(j[0]["labels"]["url"], listed.server().url());
    EXPECT_EQ(j[0]["labels"]["pid"], std::to_string(getpid()));
  }
  EXPECT_EQ(ReadJson(file).size(), 0u);
}

}  // namespace
}  // namespace ddq::metrics
