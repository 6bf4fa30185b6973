#include "bridge/bridge_node.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <mutex>
#include <thread>

#include "BoolPubSubTypes.h"
#include "BridgeStatusPubSubTypes.h"
#include "LayoutPubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "TwistPubSubTypes.h"
#include "bridge/ros2_inputs.h"
#include "core/dds/dds.h"
#include "idl/ros2_stamp.h"

namespace ddq {
namespace {

using Clock = std::chrono::steady_clock;
using dds::Participant;
using geometry_msgs::msg::PoseStamped;
using geometry_msgs::msg::PoseStampedPubSubType;
using geometry_msgs::msg::Twist;
using geometry_msgs::msg::TwistPubSubType;
using std_msgs::msg::Bool;
using std_msgs::msg::BoolPubSubType;
template <class T, class P>
using Reader = dds::Reader<T, P>;
template <class T, class P>
using Writer = dds::Writer<T, P>;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// The status topic's message: what the fleet reports, with the feed's source and refusals.
ddq_msgs::msg::BridgeStatus StatusMessage(const FleetControl& fleet, const PolicyFeed& feed,
                                          Clock::time_point now) {
  ddq_msgs::msg::BridgeStatus s;
  StampNow(&s.header());
  s.policy_source(feed.source());
  const auto& policy = fleet.policy();
  s.policy_valid(policy.has_value());
  if (policy) {
    s.policy_version(policy->version);
    s.policy_sha256(policy->sha256);
  }
  const BridgeCounters& c = fleet.counters();
  s.estop(fleet.estop());
  s.ticks(c.ticks);
  s.decisions(c.decisions);
  s.poses_invalid(c.poses_invalid);
  s.layouts_invalid(c.layouts_invalid);
  s.policies_rejected(c.policies_rejected + feed.rejected());
  for (const RobotReport& r : fleet.Reports(now)) {
    ddq_msgs::msg::RobotStatus rs;
    rs.name(r.name);
    rs.state(uint8_t(r.state));
    rs.enabled(r.enabled);
    rs.pose_age(r.pose_age);
    rs.limits(r.limits);
    rs.command().linear().x(r.sent.vx);
    rs.command().linear().y(r.sent.vy);
    rs.command().angular().z(r.sent.w);
    s.robots().push_back(rs);
  }
  return s;
}

}  // namespace

// The DDS side: one reader per input topic, one writer per robot, and the fleet between them.
struct BridgeNode::Impl {
  struct Robot {
    Robot(const std::string& name, Participant& p)
        : pose_in(std::make_unique<Reader<PoseStamped, PoseStampedPubSubType>>(
              p, "rt/" + name + "/pose", dds::Channel::kRos2, 10)),
          enable_in(std::make_unique<Reader<Bool, BoolPubSubType>>(p, "rt/" + name + "/enable",
                                                                   dds::Channel::kRos2, 10)),
          cmd_out(std::make_unique<Writer<Twist, TwistPubSubType>>(p, "rt/" + name + "/cmd_vel",
                                                                   dds::Channel::kRos2, 10)) {}
    std::unique_ptr<Reader<PoseStamped, PoseStampedPubSubType>> pose_in;
    std::unique_ptr<Reader<Bool, BoolPubSubType>> enable_in;
    std::unique_ptr<Writer<Twist, TwistPubSubType>> cmd_out;
    bool pose_this_tick = false;  // for the latency record: this tick's command answers a pose
    Clock::time_point taken{};
  };

  DdqConfig cfg;
  std::unique_ptr<PolicyFeed> feed;
  FleetControl fleet;
  dds::Participant participant;
  std::unique_ptr<Reader<Bool, BoolPubSubType>> estop_in, reset_in;
  std::unique_ptr<Writer<ddq_msgs::msg::BridgeStatus, ddq_msgs::msg::BridgeStatusPubSubType>>
      status_out;
  std::vector<Robot> robots;
  // Per team; null when the team's layouts come from a file.
  std::vector<std::unique_ptr<Reader<ddq_msgs::msg::Layout, ddq_msgs::msg::LayoutPubSubType>>>
      layout_in;
  bool record_latency = false;
  std::vector<double> latencies_ms;
  Clock::time_point next_status{};
  mutable std::mutex mu;

  Impl(const DdqConfig& c, const DdsDef& ros, std::unique_ptr<PolicyFeed> f, const BridgeOptions& o)
      : cfg(c),
        feed(std::move(f)),
        fleet(cfg.arena, cfg.bridge, o.teams, o.layouts, o.disabled),
        participant(ros, "ddq-bridge"),
        record_latency(o.record_latency) {
    estop_in = std::make_unique<Reader<Bool, BoolPubSubType>>(participant, "rt/estop",
                                                              dds::Channel::kRos2, 10);
    reset_in = std::make_unique<Reader<Bool, BoolPubSubType>>(participant, "rt/estop_reset",
                                                              dds::Channel::kRos2, 10);
    status_out = std::make_unique<
        Writer<ddq_msgs::msg::BridgeStatus, ddq_msgs::msg::BridgeStatusPubSubType>>(
        participant, "rt/bridge/status", dds::Channel::kRos2, 10);
    robots.reserve(size_t(fleet.robots()));
    for (int k = 0; k < fleet.robots(); ++k)
      robots.emplace_back("robot" + std::to_string(k), participant);
    for (int t = 0; t < fleet.teams(); ++t)
      layout_in.push_back(
          o.layouts.empty()
              ? std::make_unique<Reader<ddq_msgs::msg::Layout, ddq_msgs::msg::LayoutPubSubType>>(
                    participant, "rt/team" + std::to_string(t) + "/layout",
                    dds::Channel::kRos2Latched)
              : nullptr);
  }

  static std::string RobotName(size_t k) { return "robot" + std::to_string(k); }

  void TakePolicy() {
    std::optional<PolicyUpdate> u = feed->Poll();
    if (!u) return;
    const uint64_t version = u->version;
    const std::string bad = fleet.OfferPolicy(std::move(*u));
    if (!bad.empty())
      spdlog::warn("bridge: refused policy version {} from {}: {}", version, feed->source(), bad);
    else
      spdlog::info("bridge: policy version {} from {} is in use", version, feed->source());
  }

  // The inputs for every robot: the e-stop and its reset.
  void TakeGlobalInputs() {
    Bool b;
    while (estop_in->Take(&b))
      if (fleet.Estop(b.data()))
        spdlog::warn("bridge: e-stop latched: every robot is held at zero until rt/estop_reset");
    while (reset_in->Take(&b))
      if (fleet.EstopReset(b.data())) spdlog::warn("bridge: e-stop released by rt/estop_reset");
  }

  // Team t's inputs: its robots' enables and poses, and its layout. Taken right before the team
  // is driven, so a pose's latency to its Twist is the team's own work, not the whole fleet's.
  void TakeTeamInputs(size_t t, Clock::time_point now) {
    Bool b;
    for (size_t k = t * kNumRobots; k < (t + 1) * kNumRobots; ++k) {
      Robot& r = robots[k];
      r.pose_this_tick = false;
      while (r.enable_in->Take(&b))
        if (fleet.SetEnabled(k, b.data()))
          spdlog::info("bridge: {} {}", RobotName(k), b.data() ? "enabled" : "disabled");
      PoseStamped p;
      while (r.pose_in->Take(&p)) {
        RobotPose pose;
        if (!PoseFromMessage(p, cfg.arena.field_width, cfg.arena.field_height, &pose)) {
          fleet.PoseRefused();
          continue;
        }
        fleet.TakePose(k, pose, now);
        r.pose_this_tick = true;
        r.taken = Clock::now();
      }
    }
    if (!layout_in[t]) return;
    ddq_msgs::msg::Layout m;
    while (layout_in[t]->Take(&m)) {
      FieldLayout f;
      const std::string why = LayoutFromMessage(m, &f);
      if (!why.empty()) {
        fleet.LayoutRefused();
        spdlog::warn("bridge: refused team {}'s layout: {}", t, why);
        continue;
      }
      fleet.TakeLayout(t, f);
    }
  }

  void Send(size_t k, const BodyTwist& b) {
    Robot& r = robots[k];
    Twist msg;
    msg.linear().x(b.vx);
    msg.linear().y(b.vy);
    msg.angular().z(b.w);
    r.cmd_out->Write(msg);
    if (record_latency && r.pose_this_tick)
      latencies_ms.push_back(1e3 * Seconds(Clock::now() - r.taken));
  }

  void Tick() {
    const auto now = Clock::now();
    TakePolicy();
    TakeGlobalInputs();
    for (size_t t = 0; t < size_t(fleet.teams()); ++t) {
      TakeTeamInputs(t, now);
      const auto cmds = fleet.DriveTeam(t, now);
      for (size_t i = 0; i < cmds.size(); ++i) Send(t * kNumRobots + i, cmds[i]);
    }
    fleet.EndTick();
    if (now >= next_status) {
      next_status = now + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(1.0 / cfg.bridge.status_hz));
      status_out->Write(StatusMessage(fleet, *feed, now));
    }
  }

  void StopAll(double seconds) {
    const auto zeros = fleet.StopAll();
    for (size_t k = 0; k < robots.size(); ++k) {
      robots[k].pose_this_tick = false;  // not a pose's answer: no latency sample
      Send(k, zeros[k]);
    }
    // One deadline for the whole fleet, not `seconds` per robot.
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(seconds));
    for (Robot& r : robots) r.cmd_out->WaitForAcknowledgments(Seconds(end - Clock::now()));
  }
};

BridgeNode::BridgeNode(const DdqConfig& cfg, const DdsDef& ros, std::unique_ptr<PolicyFeed> feed,
                       const BridgeOptions& options)
    : impl_(std::make_unique<Impl>(cfg, ros, std::move(feed), options)) {}

BridgeNode::~BridgeNode() {
  try {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->StopAll(1.0);
  } catch (const std::exception& e) {
    spdlog::error("bridge: could not send the final zeros: {}", e.what());
  }
}

void BridgeNode::Tick() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->Tick();
}

void BridgeNode::StopAll(double seconds) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->StopAll(seconds);
}

void BridgeNode::Run(const std::atomic<bool>* stop, double max_seconds) {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / impl_->cfg.bridge.command_hz));
  const auto t0 = Clock::now();
  auto next = t0;
  try {
    while (!stop_ && !(stop && stop->load())) {
      const auto now = Clock::now();
      if (max_seconds > 0 && Seconds(now - t0) >= max_seconds) break;
      Tick();
      next += period;
      if (Clock::now() - next > std::chrono::seconds(1)) next = Clock::now();  // e.g. suspended
      std::this_thread::sleep_until(next);
    }
  } catch (...) {
    spdlog::error("bridge: internal fault; sending zero to every robot");
    StopAll(1.0);
    throw;
  }
  StopAll(1.0);
}

void BridgeNode::SetEnabled(int robot, bool on) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->fleet.SetEnabled(size_t(robot), on);
}

void BridgeNode::ResetEstop() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->fleet.EstopReset(true);
}

TeamProgress BridgeNode::progress(int team) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->fleet.progress(size_t(team));
}

BridgeCounters BridgeNode::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  BridgeCounters c = impl_->fleet.counters();
  c.policies_rejected += impl_->feed->rejected();
  c.malformed = impl_->estop_in->malformed() + impl_->reset_in->malformed();
  for (const auto& r : impl_->robots)
    c.malformed += r.pose_in->malformed() + r.enable_in->malformed();
  for (const auto& in : impl_->layout_in)
    if (in) c.malformed += in->malformed();
  return c;
}

bool BridgeNode::estop() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->fleet.estop();
}

uint64_t BridgeNode::policy_version() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->fleet.policy() ? impl_->fleet.policy()->version : 0;
}

std::vector<double> BridgeNode::TakeLatenciesMs() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<double> out;
  out.swap(impl_->latencies_ms);
  return out;
}

int BridgeNode::robots() const { return impl_->fleet.robots(); }

}  // namespace ddq
