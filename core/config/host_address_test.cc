#include "core/config/host_address.h"

#include <gtest/gtest.h>

#include "core/config/run_config.h"
#include "tests/fake_hosts.h"

namespace ddq {
namespace {

const HostResolver kStockDebian = testing::StockDebianHosts();

TEST(HostAddress, ANameBindsItsFirstIpv4AddressEvenWhenIpv6ComesFirst) {
  const BindAddress b = ChooseBindAddress("localhost", "metrics", kStockDebian);
  EXPECT_EQ(b.address, "127.0.0.1");
  EXPECT_FALSE(b.ipv6);
  EXPECT_EQ(b.note,
            "'localhost' is ::1, 127.0.0.1: bound 127.0.0.1 (IPv4; the others are not "
            "served)");
  EXPECT_EQ(ChooseBindAddress("node01", "metrics", kStockDebian).address, "198.51.100.2");
}

TEST(HostAddress, ANameWithOnlyIpv6BindsThat) {
  const BindAddress b = ChooseBindAddress("ip6-localhost", "metrics", kStockDebian);
  EXPECT_EQ(b.address, "::1");
  EXPECT_TRUE(b.ipv6);
  EXPECT_EQ(b.note, "'ip6-localhost' is ::1: bound ::1 (IPv6)");
}

TEST(HostAddress, NumericAddressesAreNotResolved) {
  const HostResolver never = [](const std::string& host, std::string*) -> std::vector<std::string> {
    ADD_FAILURE() << "resolved " << host;
    return {};
  };
  EXPECT_EQ(ChooseBindAddress("127.0.0.1", "x", never).address, "127.0.0.1");
  EXPECT_EQ(ChooseBindAddress("::1", "x", never).address, "::1");
  EXPECT_TRUE(ChooseBindAddress("::", "x", never).ipv6);
  EXPECT_EQ(ChooseBindAddress("", "x", never).address, "0.0.0.0");
  EXPECT_EQ(ChooseBindAddress("127.0.0.1", "x", never).note, "");
  EXPECT_EQ(ResolveIpv4("198.51.100.7", "dds.interfaces", never), "198.51.100.7");
}

TEST(HostAddress, AnUnknownNameIsAnErrorNamingWhatAndTheHost) {
  try {
    ChooseBindAddress("no-such-host.invalid", "model server", kStockDebian);
    FAIL() << "an unknown name was bound";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(),
                 "model server: host name 'no-such-host.invalid' does not resolve (Name or "
                 "service not known)");
  }
}

TEST(HostAddress, DdsHostsTakeTheFirstIpv4AndRefuseANameWithNone) {
  EXPECT_EQ(ResolveIpv4("localhost", "dds.interfaces", kStockDebian), "127.0.0.1");
  try {
    ResolveIpv4("ip6-localhost", "dds.initial_peers", kStockDebian);
    FAIL() << "an IPv6-only name gave an IPv4 address";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "config key 'dds.initial_peers': host name 'ip6-localhost' does not resolve to "
                 "an IPv4 address (it has only ::1)");
  }
}

TEST(HostAddress, HostPortBracketsIpv6) {
  EXPECT_EQ(HostPort("127.0.0.1", 9464), "127.0.0.1:9464");
  EXPECT_EQ(HostPort("::1", 9464), "[::1]:9464");
  EXPECT_EQ(HostPort("node01", 1), "node01:1");
}

TEST(HostAddress, SplitListenTakesNamesIpv4AndBracketedIpv6) {
  using P = std::pair<std::string, int>;
  EXPECT_EQ(SplitListen("127.0.0.1:8470", "--listen"), (P{"127.0.0.1", 8470}));
  EXPECT_EQ(SplitListen("node01:0", "--listen"), (P{"node01", 0}));
  EXPECT_EQ(SplitListen(":8470", "--listen"), (P{"127.0.0.1", 8470}));
  EXPECT_EQ(SplitListen("[::1]:8470", "--listen"), (P{"::1", 8470}));
  for (const char* bad :
       {"8470", "::1:8470", "[::1]8470", "[::1", "[nope]:1", "h:65536", "h:", "h:-1", "h:12a"}) {
    try {
      SplitListen(bad, "--listen");
      ADD_FAILURE() << bad << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("--listen '") + bad + "'"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(ServiceConfig, ResolvesDdsHostNamesThroughTheResolverItIsGiven) {
  EXPECT_EQ(ParseHostPort("node01:11811", kStockDebian),
            (std::pair<std::string, int>{"198.51.100.2", 11811}));
  EXPECT_EQ(ParseInterfaces("localhost, 198.51.100.3", kStockDebian),
            (std::vector<std::string>{"127.0.0.1", "198.51.100.3"}));
  EXPECT_EQ(ParseInitialPeers("node01,localhost", kStockDebian),
            (std::vector<std::string>{"198.51.100.2", "127.0.0.1"}));
  EXPECT_TRUE(ParseInitialPeers("", kStockDebian).empty());
  // Valid names that do not resolve pass the config check and fail at use, naming the key.
  const DdqConfig cfg = LoadConfig("", {"dds.discovery_server=no-such-host.invalid:11811",
                                        "dds.interfaces=no-such-host.invalid"});
  try {
    ParseHostPort(cfg.dds.discovery_server, kStockDebian);
    FAIL() << "an unresolvable host resolved";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "config key 'dds.discovery_server': host name 'no-such-host.invalid' does not "
                 "resolve to an IPv4 address (Name or service not known)");
  }
  EXPECT_THROW(ParseInterfaces(cfg.dds.interfaces, kStockDebian), ConfigError);
}

// The system resolver on this machine: whatever `localhost` is here, the DDS hosts get its
// IPv4 address. Skips, naming the reason, where localhost has no address (a chroot with no
// /etc/hosts).
TEST(ServiceConfig, LocalhostResolvesToLoopbackOnThisMachine) {
  std::string error;
  const std::vector<std::string> all = SystemResolve("localhost", &error);
  if (all.empty()) GTEST_SKIP() << "'localhost' does not resolve on this machine: " << error;
  bool has_v4 = false;
  for (const std::string& a : all) has_v4 = has_v4 || IsIpv4Literal(a);
  if (!has_v4) GTEST_SKIP() << "'localhost' has no IPv4 address on this machine";
  EXPECT_EQ(ParseInterfaces("localhost"), std::vector<std::string>{"127.0.0.1"});
}

}  // namespace
}  // namespace ddq
