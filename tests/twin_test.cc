// `ddq twin` as a real process on a ROS 2 domain of this test's own (ROS_DOMAIN_ID 150-151,
// loopback only): ROS 2's type names, poses at the configured rate, the layout latched for late
// joiners, robots that move on cmd_vel and stop when commands stop, bad commands dropped.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "LayoutPubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "TwistPubSubTypes.h"
#include "core/dds/dds.h"
#include "proc_util.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using geometry_msgs::msg::PoseStamped;
using geometry_msgs::msg::PoseStampedPubSubType;
using geometry_msgs::msg::Twist;
using geometry_msgs::msg::TwistPubSubType;
using testing::DdqBinary;
using testing::Proc;

DdsDef TestDomain(int domain) {
  DdsDef d;  // the local profile: shared memory and loopback only
  d.domain = domain;
  return d;
}

std::string Layouts() { return std::string(DDQ_SOURCE_DIR) + "/configs/layouts/paper.yaml"; }

// Starts `ddq twin` on ROS_DOMAIN_ID `domain`.
std::unique_ptr<Proc> StartTwin(int domain, const std::string& dir,
                                const std::vector<std::string>& more) {
  ::setenv("ROS_DOMAIN_ID", std::to_string(domain).c_str(), 1);
  std::vector<std::string> cmd = {DdqBinary(), "twin", "--layout", Layouts(),
                                  "--seconds", "60",   "--json"};
  cmd.insert(cmd.end(), more.begin(), more.end());
  auto p = std::make_unique<Proc>(cmd, dir + "/twin.out", dir + "/twin.err");
  ::unsetenv("ROS_DOMAIN_ID");
  return p;
}

std::string TempDir(const std::string& name) { return testing::FreshDir("twin", name); }

TEST(TwinWire, TypeNamesAreRos2s) {
  EXPECT_STREQ(TwistPubSubType().getName(), "geometry_msgs::msg::dds_::Twist_");
  EXPECT_STREQ(PoseStampedPubSubType().getName(), "geometry_msgs::msg::dds_::PoseStamped_");
  EXPECT_STREQ(ddq_msgs::msg::LayoutPubSubType().getName(), "ddq_msgs::msg::dds_::Layout_");
  // ROS 2's default QoS, set explicitly: reliable, volatile, keep-last 10.
  const auto w = dds::WriterQos(dds::Channel::kRos2, 1);
  EXPECT_EQ(w.reliability().kind, eprosima::fastdds::dds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(w.durability().kind, eprosima::fastdds::dds::VOLATILE_DURABILITY_QOS);
  EXPECT_EQ(w.history().kind, eprosima::fastdds::dds::KEEP_LAST_HISTORY_QOS);
  EXPECT_EQ(w.history().depth, 10);
}

TEST(Twin, PublishesPosesAtItsRateAndLatchesTheLayout) {
  const std::string d = TempDir("rate");
  auto twin = StartTwin(150, d, {"--teams", "2", "--set", "twin.pose_hz=20"});
  dds::Participant p(TestDomain(150), "twin-test");
  dds::Reader<PoseStamped, PoseStampedPubSubType> poses(p, "rt/robot4/pose", dds::Channel::kRos2,
                                                        10);
  PoseStamped s;
  ASSERT_TRUE(poses.Wait(30)) << twin->err();
  while (poses.Take(&s)) {
  }
  // The rate from the poses' own header stamps, not from this process's clock: the median gap
  // of 40 in a row is 1/20 s (the twin keeps an absolute schedule; a late pose is followed by
  // an early one, and a busy machine moves the mean, not the median).
  std::vector<double> stamps;
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (stamps.size() < 41 && Clock::now() < deadline)
    if (poses.Wait(0.1))
      while (poses.Take(&s))
        stamps.push_back(s.header().stamp().sec() + 1e-9 * s.header().stamp().nanosec());
  ASSERT_GE(stamps.size(), 41u) << twin->err();
  std::vector<double> gaps;
  for (size_t k = 1; k < stamps.size(); ++k) gaps.push_back(stamps[k] - stamps[k - 1]);
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  EXPECT_NEAR(gaps[gaps.size() / 2], 0.05, 0.01) << twin->err();
  EXPECT_EQ(s.header().frame_id(), "field");
  // Robot 4 is team 1's middle robot, on layout1 (teams take the file's layouts in turn).
  EXPECT_NEAR(s.pose().position().x(), 0.95, 0.6);
  // A late joiner still gets each team's layout.
  dds::Reader<ddq_msgs::msg::Layout, ddq_msgs::msg::LayoutPubSubType> layout(
      p, "rt/team0/layout", dds::Channel::kRos2Latched);
  ASSERT_TRUE(layout.Wait(10));
  ddq_msgs::msg::Layout l;
  ASSERT_TRUE(layout.Take(&l));
  EXPECT_NEAR(l.boxes()[0].length(), 0.85, 1e-6);  // the paper layout's medium box
  EXPECT_NEAR(l.obstacles()[1].center_y(), 2.10, 1e-6);
  twin->Signal(SIGTERM);
  ASSERT_TRUE(twin->Wait(20));
  EXPECT_EQ(twin->exit_code(), 143) << twin->err();
  EXPECT_EQ(nlohmann::json::parse(twin->out())["robots"], 6);
  fs::remove_all(d);
}

TEST(Twin, MovesOnCmdVelAndStopsWhenCommandsStop) {
  const std::string d = TempDir("timeout");
  // A command timeout well above the 50 ms between this test's commands, so that a busy
  // machine that delays one write does not stop the robot mid-drive.
  auto twin = StartTwin(151, d, {"--set", "twin.pose_noise=0", "twin.command_timeout=1.0"});
  dds::Participant p(TestDomain(151), "twin-test");
  dds::Reader<PoseStamped, PoseStampedPubSubType> poses(p, "rt/robot0/pose", dds::Channel::kRos2,
                                                        10);
  dds::Writer<Twist, TwistPubSubType> cmd(p, "rt/robot0/cmd_vel", dds::Channel::kRos2, 10);
  auto latest_x = [&](double wait) {
    PoseStamped s;
    double x = NAN;
    const auto t0 = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - t0).count() < wait)
      if (poses.Wait(0.05))
        while (poses.Take(&s)) x = s.pose().position().x();
    return x;
  };
  ASSERT_TRUE(poses.Wait(30)) << twin->err();
  for (int k = 0; k < 100 && cmd.matched() == 0; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const double x0 = latest_x(0.3);
  ASSERT_TRUE(std::isfinite(x0));
  // A NaN command is dropped; the robot does not move on it.
  Twist bad;
  bad.linear().x(std::nan(""));
  cmd.Write(bad);
  EXPECT_NEAR(latest_x(0.5), x0, 0.002);
  // 0.15 m/s along +x for 1.5 s, commanded at 20 Hz.
  Twist go;
  go.linear().x(0.15);
  const auto t0 = Clock::now();
  while (Clock::now() - t0 < std::chrono::milliseconds(1500)) {
    cmd.Write(go);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double x1 = latest_x(0.1);
  EXPECT_GT(x1 - x0, 0.1) << "the robot did not move on cmd_vel";
  // No more commands: once the twin says the timeout has passed (its log), and after the
  // wheels' lag, it stands still.
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (twin->err().find("robot0 has had no cmd_vel") == std::string::npos &&
         Clock::now() < deadline)
    latest_x(0.05);
  ASSERT_NE(twin->err().find("robot0 has had no cmd_vel"), std::string::npos) << twin->err();
  latest_x(0.5);
  const double x2 = latest_x(0.1), x3 = latest_x(0.6);
  EXPECT_NEAR(x3, x2, 0.002) << "still moving after the command timeout";
  twin->Signal(SIGTERM);
  ASSERT_TRUE(twin->Wait(20));
  EXPECT_EQ(twin->exit_code(), 143) << twin->err();
  const auto j = nlohmann::json::parse(twin->out());
  EXPECT_GE(j["commands_invalid"].get<int>(), 1);
  EXPECT_GE(j["timeouts"].get<int>(), 1);
  EXPECT_NE(twin->err().find("robot0 has had no cmd_vel"), std::string::npos) << twin->err();
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
