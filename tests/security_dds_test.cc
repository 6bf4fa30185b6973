// DDS Security with the files of `ddq pki init`, on real participants (shared memory and
// loopback, domains 173-176, 179 and 182 of this file's own): an authenticated learner and actor
// talk; a participant with no certificate hears nothing and is heard by no one; an actor's identity
// cannot write the learner's topics.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "TwistPubSubTypes.h"
#include "core/config/run_config.h"
#include "core/dds/dds.h"
#include "core/dds/security_choice.h"
#include "core/security/pki.h"
#include "tests/temp_tree.h"
#include "trainingPubSubTypes.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using Status = dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType>;
using StatusOut = dds::Writer<wire::LearnerStatus, wire::LearnerStatusPubSubType>;

struct SecureDomain {
  explicit SecureDomain(int domain) {
    dir = testing::OwnedDir("secdds_" + std::to_string(domain));
    fs::remove_all(dir);
    pki::PkiOptions o;
    o.training_domain = domain;
    o.robots_domain = domain;
    pki::InitPki(dir, o);
    plain.domain = domain;
  }
  ~SecureDomain() { fs::remove_all(dir); }
  DdsDef As(const std::string& role) const {
    DdsDef d = plain;
    d.security_dir = dir;
    d.security_role = role;
    return d;
  }
  std::string dir;
  DdsDef plain;
};

template <class Pred>
bool WaitFor(Pred pred, double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < seconds) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

// What an intruder writes: a finished status every 100 ms for 2 s (time enough to be matched).
void WriteFinishedFor2s(StatusOut& out) {
  wire::LearnerStatus finished;
  finished.state(wire::LEARNER_FINISHED);
  for (int k = 0; k < 20; ++k) {
    out.Write(finished);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

TEST(SecureDds, AuthenticatedRolesTalkAndAnUnauthenticatedPeerIsNotHeard) {
  const SecureDomain d(173);
  dds::Participant learner(d.As("learner"), "learner");
  dds::Participant actor(d.As("actor"), "actor");
  StatusOut out(learner, dds::kStatusTopic, dds::Channel::kStatus);
  Status in(actor, dds::kStatusTopic, dds::Channel::kStatus, 16);
  ASSERT_TRUE(WaitFor([&] { return out.matched() > 0 && in.matched() > 0; }, 20))
      << "the authenticated learner and actor did not match";
  wire::LearnerStatus s;
  s.episodes(7);
  ASSERT_TRUE(out.Write(s));
  wire::LearnerStatus got;
  ASSERT_TRUE(WaitFor([&] { return in.Take(&got); }, 10));
  EXPECT_EQ(got.episodes(), 7u);

  // No certificate: it joins the domain, but no secure endpoint matches it, either way. First
  // a reader alone (it would match the learner's writer), then a writer alone.
  {
    dds::Participant eavesdropper(d.plain, "eavesdropper");
    Status spy(eavesdropper, dds::kStatusTopic, dds::Channel::kStatus, 16);
    for (int k = 0; k < 20; ++k) {
      s.episodes(100 + uint64_t(k));
      out.Write(s);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    EXPECT_EQ(spy.matched(), 0u);
    EXPECT_FALSE(spy.Take(&got)) << "the unauthenticated peer read the learner's status";
    while (in.Take(&got)) {
    }
  }
  dds::Participant intruder(d.plain, "intruder");
  StatusOut fake(intruder, dds::kStatusTopic, dds::Channel::kStatus);
  WriteFinishedFor2s(fake);
  EXPECT_EQ(fake.matched(), 0u);
  s.episodes(8);
  ASSERT_TRUE(out.Write(s));
  ASSERT_TRUE(WaitFor([&] { return in.Take(&got); }, 10));
  EXPECT_EQ(got.episodes(), 8u);
  EXPECT_NE(got.state(), wire::LEARNER_FINISHED);
  EXPECT_FALSE(in.Take(&got)) << "the unauthenticated peer's status arrived";
}

TEST(SecureDds, AnActorsIdentityCannotPublishTheLearnersTopics) {
  const SecureDomain d(174);
  dds::Participant actor(d.As("actor"), "actor");
  EXPECT_THROW(StatusOut(actor, dds::kStatusTopic, dds::Channel::kStatus), std::runtime_error);
  EXPECT_THROW((dds::Writer<wire::Weights, wire::WeightsPubSubType>(actor, dds::kWeightsTopic,
                                                                    dds::Channel::kWeights)),
               std::runtime_error);
  // What it may publish, it can.
  EXPECT_NO_THROW((dds::Writer<wire::EpisodeStats, wire::EpisodeStatsPubSubType>(
      actor, dds::kEpisodesTopic, dds::Channel::kEvents, 8)));
}

// An intruder with a complete PKI of its own (its CA, a "learner" identity that may publish
// weights and status): its certificate does not chain to the run's CA, so nothing matches it.
TEST(SecureDds, AnIdentityFromAnotherCaIsNotMatched) {
#if defined(DDQ_ASAN)
  // Fast DDS 2.9.1's PKI-DH leaks libcrypto objects when a handshake with an identity of
  // another CA fails (LeakSanitizer: ~8 KB, every frame inside libcrypto). The Release build
  // runs this test; the leak is not ours to suppress for every test.
  GTEST_SKIP() << "Fast DDS 2.9.1 leaks on a failed PKI-DH handshake (see the comment)";
#endif
  const SecureDomain d(176);
  pki::PkiOptions o;
  o.training_domain = o.robots_domain = 176;
  const std::string rogue_dir = d.dir + "_rogue";
  fs::remove_all(rogue_dir);
  pki::InitPki(rogue_dir, o);
  DdsDef impostor = d.plain;
  impostor.security_dir = rogue_dir;
  impostor.security_role = "learner";
  dds::Participant actor(d.As("actor"), "actor");
  Status in(actor, dds::kStatusTopic, dds::Channel::kStatus, 16);
  dds::Participant intruder(impostor, "intruder");
  StatusOut fake(intruder, dds::kStatusTopic, dds::Channel::kStatus);
  dds::Writer<wire::Weights, wire::WeightsPubSubType> weights(intruder, dds::kWeightsTopic,
                                                              dds::Channel::kWeights);
  WriteFinishedFor2s(fake);
  EXPECT_EQ(fake.matched(), 0u);
  EXPECT_EQ(weights.matched(), 0u);
  EXPECT_EQ(in.matched(), 0u);
  wire::LearnerStatus got;
  EXPECT_FALSE(in.Take(&got)) << "a status from another CA's identity arrived";
  fs::remove_all(rogue_dir);
}

// The robots' domain under security: the bridge's commands reach a robot (the twin's identity),
// and no other identity can even create a cmd_vel writer.
TEST(SecureDds, OnTheRobotsDomainOnlyTheBridgeCanCommandARobot) {
  const SecureDomain d(179);
  using Twist = geometry_msgs::msg::Twist;
  using TwistType = geometry_msgs::msg::TwistPubSubType;
  const std::string topic = "rt/robot0/cmd_vel";
  dds::Participant bridge(d.As("bridge"), "bridge");
  dds::Participant robot(d.As("twin"), "robot");
  dds::Writer<Twist, TwistType> cmd(bridge, topic, dds::Channel::kRos2, 10);
  dds::Reader<Twist, TwistType> in(robot, topic, dds::Channel::kRos2, 10);
  ASSERT_TRUE(WaitFor([&] { return cmd.matched() > 0 && in.matched() > 0; }, 20))
      << "the bridge and the robot did not match";
  Twist t;
  t.linear().x(0.25);
  ASSERT_TRUE(cmd.Write(t));
  Twist got;
  ASSERT_TRUE(WaitFor([&] { return in.Take(&got); }, 10));
  EXPECT_EQ(got.linear().x(), 0.25);
  for (const char* role : {"twin", "actor", "learner"}) {
    dds::Participant other(d.As(role), role);
    EXPECT_THROW((dds::Writer<Twist, TwistType>(other, topic, dds::Channel::kRos2, 10)),
                 std::runtime_error)
        << role << " may write cmd_vel";
  }
}

// Fast DDS 2.9.1 cannot run a discovery server with security: the cluster profile must be
// given initial peers, and says so.
TEST(SecureDds, TheSecureClusterProfileNeedsInitialPeers) {
  const SecureDomain d(175);
  DdsDef def = d.As("actor");
  def.profile = DdsProfile::kCluster;
  try {
    dds::Participant p(def, "actor");
    FAIL() << "a secure discovery-server client was started";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("needs dds.initial_peers"), std::string::npos) << e.what();
  }
}

TEST(SecureDds, AMissingFileIsNamed) {
  const SecureDomain d(175);
  fs::remove(d.dir + "/actor.key.pem");
  try {
    dds::Participant p(d.As("actor"), "actor");
    FAIL() << "a participant started without its key";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("actor.key.pem is missing"), std::string::npos)
        << e.what();
  }
}

// ROS 2's switches for a secured robot (ROS_SECURITY_*), set for one test and then cleared.
struct Ros2SecurityEnv {
  Ros2SecurityEnv(const std::string& keystore, const char* strategy) {
    ::setenv("ROS_SECURITY_ENABLE", "true", 1);
    ::setenv("ROS_SECURITY_KEYSTORE", keystore.c_str(), 1);
    if (strategy) ::setenv("ROS_SECURITY_STRATEGY", strategy, 1);
  }
  ~Ros2SecurityEnv() {
    for (const char* v : {"ROS_SECURITY_ENABLE", "ROS_SECURITY_KEYSTORE", "ROS_SECURITY_STRATEGY",
                          "ROS_SECURITY_ENCLAVE_OVERRIDE"})
      ::unsetenv(v);
  }
};

// `ddq pki init --ros2`'s keystore, read through ROS 2's own switches as the bridge and the twin
// read it (dds::RobotsDomainDds): every signature verifies against the keystore's CA; the bridge's
// enclave commands a robot's enclave; the robots' enclave cannot even create a cmd_vel writer;
// a peer with no certificate is matched by no one; and a missing enclave is refused under
// Enforce and warned about (no security) otherwise.
TEST(SecureDds, AnSros2KeystoreLetsOnlyTheBridgesEnclaveCommandARobot) {
  const int domain = 182;
  const std::string dir = testing::OwnedDir("secdds_sros2");
  fs::remove_all(dir);
  pki::InitRos2Keystore(dir, {domain, 30});
  const auto sh = [](const std::string& cmd) {
    return std::system((cmd + " >/dev/null 2>&1").c_str());
  };
  if (sh("openssl version") == 0) {
    for (const char* e : {"/ddq/bridge", "/ddq/robots"}) {
      const std::string ed = dir + "/enclaves" + e;
      EXPECT_EQ(sh("openssl verify -CAfile " + ed + "/identity_ca.cert.pem " + ed + "/cert.pem"), 0)
          << e;
      EXPECT_EQ(sh("openssl smime -verify -CAfile " + ed + "/permissions_ca.cert.pem -in " + ed +
                   "/permissions.p7s -out /dev/null"),
                0)
          << e;
      EXPECT_EQ(sh("openssl smime -verify -CAfile " + dir + "/public/ca.cert.pem -in " + ed +
                   "/governance.p7s -out /dev/null"),
                0)
          << e;
    }
  }
  struct stat st {};
  ASSERT_EQ(::stat((dir + "/enclaves/ddq/bridge/key.pem").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_THROW(pki::InitRos2Keystore(dir, {domain, 30}), std::runtime_error);

  DdsDef plain;
  plain.domain = domain;
  using Twist = geometry_msgs::msg::Twist;
  using TwistType = geometry_msgs::msg::TwistPubSubType;
  const std::string topic = "rt/robot0/cmd_vel";
  {
    const Ros2SecurityEnv env(dir, "Enforce");
    const DdsDef bridge_def = dds::RobotsDomainDds(plain, domain, "/ddq/bridge", "test bridge");
    const DdsDef robot_def = dds::RobotsDomainDds(plain, domain, "/ddq/robots", "test twin");
    EXPECT_TRUE(bridge_def.security_enclave);
    EXPECT_EQ(bridge_def.security_dir, dir + "/enclaves/ddq/bridge");
    dds::Participant bridge(bridge_def, "bridge");
    dds::Participant robot(robot_def, "robot");
    dds::Participant intruder(plain, "intruder");
    dds::Writer<Twist, TwistType> cmd(bridge, topic, dds::Channel::kRos2, 10);
    dds::Writer<Twist, TwistType> fake(intruder, topic, dds::Channel::kRos2, 10);
    dds::Reader<Twist, TwistType> in(robot, topic, dds::Channel::kRos2, 10);
    ASSERT_TRUE(WaitFor([&] { return cmd.matched() > 0 && in.matched() > 0; }, 20))
        << "the bridge's and the robots' enclaves did not match";
    Twist t;
    t.linear().x(0.25);
    for (int k = 0; k < 20; ++k) {  // 2 s of the intruder's commands: time to be matched
      Twist bad;
      bad.linear().x(0.9);
      fake.Write(bad);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(cmd.Write(t));
    Twist got;
    ASSERT_TRUE(WaitFor([&] { return in.Take(&got); }, 10));
    EXPECT_EQ(got.linear().x(), 0.25);
    EXPECT_FALSE(in.Take(&got)) << "a second command arrived: " << got.linear().x();
    EXPECT_EQ(fake.matched(), 0) << "a peer with no certificate reached the robot";
    EXPECT_EQ(in.matched(), 1);
    EXPECT_THROW((dds::Writer<Twist, TwistType>(robot, topic, dds::Channel::kRos2, 10)),
                 std::runtime_error)
        << "the robots' enclave may write cmd_vel";
    // An enclave the keystore does not have: refused under Enforce, by name.
    ::setenv("ROS_SECURITY_ENCLAVE_OVERRIDE", "/ddq/nobody", 1);
    try {
      dds::RobotsDomainDds(plain, domain, "/ddq/bridge", "test bridge");
      ADD_FAILURE() << "a missing enclave was accepted under Enforce";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("/enclaves/ddq/nobody/identity_ca.cert.pem is missing"),
                std::string::npos)
          << e.what();
    }
  }
  {
    // Without ROS 2's switches, a process's own PKI secures the robots' domain, unless it is a
    // training run's (`ddq bridge --live`: own_pki false).
    DdsDef with_pki = plain;
    with_pki.security_dir = "/etc/ddq/pki";
    with_pki.security_role = "bridge";
    EXPECT_EQ(dds::RobotsDomainDds(with_pki, domain, "/ddq/bridge", "t").security_dir,
              "/etc/ddq/pki");
    const DdsDef live = dds::RobotsDomainDds(with_pki, domain, "/ddq/bridge", "t", false);
    EXPECT_TRUE(live.security_dir.empty());
    EXPECT_TRUE(live.security_role.empty());
  }
  {
    const Ros2SecurityEnv env(dir + "/no-such-keystore", nullptr);  // Permissive, ROS 2's default
    const DdsDef open = dds::RobotsDomainDds(plain, domain, "/ddq/bridge", "test bridge");
    EXPECT_TRUE(open.security_dir.empty());
    EXPECT_FALSE(open.security_enclave);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ddq
