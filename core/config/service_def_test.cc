// The dds/service config sections: defaults that keep traffic local, and clear errors.
#include <gtest/gtest.h>

#include "core/config/run_config.h"

namespace ddq {
namespace {

TEST(ServiceConfig, DefaultsStayOffRosDomainAndOnLoopback) {
  const DdqConfig cfg = LoadConfig("", {});
  EXPECT_NE(cfg.dds.domain, 0);
  EXPECT_EQ(cfg.dds.profile, DdsProfile::kLocal);
  EXPECT_EQ(ParseInterfaces(cfg.dds.interfaces), std::vector<std::string>{"127.0.0.1"});
}

TEST(ServiceConfig, BadValuesNameTheirKey) {
  auto error_of = [](const std::string& set) {
    try {
      LoadConfig("", {set});
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of("dds.profile=wan").find("dds.profile"), std::string::npos);
  EXPECT_NE(error_of("dds.domain=300").find("dds.domain"), std::string::npos);
  EXPECT_NE(error_of("dds.interfaces=10.0.0.300").find("dds.interfaces"), std::string::npos);
  EXPECT_NE(error_of("dds.discovery_server=localhost").find("dds.discovery_server"),
            std::string::npos);
  EXPECT_NE(error_of("dds.discovery_server=10.1.2.3:99999").find("dds.discovery_server"),
            std::string::npos);
  EXPECT_NE(error_of("service.epsilon=greedy").find("service.epsilon"), std::string::npos);
  EXPECT_NE(error_of("service.publish_interval=0").find("service.publish_interval"),
            std::string::npos);
  EXPECT_NE(error_of("service.run_id=a b").find("service.run_id 'a b' holds ' '"),
            std::string::npos);
  EXPECT_NE(error_of("service.run_id=" + std::string(65, 'x')).find("at most 64"),
            std::string::npos);
  EXPECT_NE(error_of("service.learner_id=xyz").find("service.learner_id 'xyz'"), std::string::npos);
}

TEST(ServiceConfig, RunAndLearnerIds) {
  const DdqConfig cfg = LoadConfig(
      "", {"service.run_id=20261217-211300-2d272b", "service.learner_id=26b3cc3dabc72cf8"});
  EXPECT_EQ(cfg.service.run_id, "20261217-211300-2d272b");
  EXPECT_EQ(LearnerIdOf(cfg.service), 0x26b3cc3dabc72cf8u);
  EXPECT_EQ(LearnerIdOf(LoadConfig("", {}).service), 0u);
}

TEST(ServiceConfig, ParsesAddressLists) {
  EXPECT_EQ(ParseInterfaces("198.51.100.1, 198.51.100.2"),
            (std::vector<std::string>{"198.51.100.1", "198.51.100.2"}));
  EXPECT_EQ(ParseHostPort("198.51.100.1:11811"),
            (std::pair<std::string, int>{"198.51.100.1", 11811}));
}

// Host names are resolved where the participant is made; a bad one names the key.
// Resolution itself is tested through a fixed resolver in host_address_test.cc.
TEST(ServiceConfig, RefusesMalformedHostsWhenTheConfigLoads) {
  EXPECT_NO_THROW(LoadConfig("", {"dds.discovery_server=no-such-host.invalid:11811",
                                  "dds.interfaces=node01, 198.51.100.2"}));
  for (const char* bad :
       {"dds.interfaces=bad_name", "dds.interfaces=-x.example", "dds.discovery_server=node01",
        "dds.discovery_server=a b:1", "dds.initial_peers=198.51.100.1,,"}) {
    EXPECT_THROW(LoadConfig("", {bad}), ConfigError) << bad;
  }
}

TEST(ServiceConfig, SameRunIgnoresDeploymentButNotLearning) {
  const DdqConfig a = LoadConfig("", {});
  EXPECT_TRUE(SameRun(a, LoadConfig("", {"dds.domain=9", "service.actors=4", "train.episodes=5",
                                         "run.threads=2"})));
  EXPECT_FALSE(SameRun(a, LoadConfig("", {"learner.discount=0.8"})));
  EXPECT_FALSE(SameRun(a, LoadConfig("", {"run.arenas=4"})));
}

}  // namespace
}  // namespace ddq
