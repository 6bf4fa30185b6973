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
#include "bridge/ros2_header.h"
#include "bridge/ros2_inputs.h"
#include "core/dds/dds.h"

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

bool SameLayout(const FieldLayout& a, const FieldLayout& b) {
  if (a.width != b.width || a.height != b.height) return false;
  for (size_t k = 0; k < a.rects.size(); ++k)
    if (a.rects[k].center.x != b.rects[k].center.x || a.rects[k].center.y != b.rects[k].center.y ||
        a.rects[k].half.x != b.rects[k].half.x || a.rects[k].half.y != b.rects[k].half.y ||
        a.rects[k].angle != b.rects[k].angle)
      return false;
  for (size_t j = 0; j < a.targets.size(); ++j)
    if (a.targets[j].x != b.targets[j].x || a.targets[j].y != b.targets[j].y) return false;
  return true;
}

}  // namespace

struct BridgeNode::Impl {
  struct Robot {
    Robot(std::string n, Participant& p, const BridgeDef& def, double radius)
        : name(std::move(n)),
          pose_in(std::make_unique<Reader<PoseStamped, PoseStampedPubSubType>>(
              p, "rt/" + name + "/pose", dds::Channel::kRos2, 10)),
          enable_in(std::make_unique<Reader<Bool, BoolPubSubType>>(p, "rt/" + name + "/enable",
                                                                   dds::Channel::kRos2, 10)),
          cmd_out(std::make_unique<Writer<Twist, TwistPubSubType>>(p, "rt/" + name + "/cmd_vel",
                                                                   dds::Channel::kRos2, 10)),
          safety(def, radius) {}
    std::string name;
    std::unique_ptr<Reader<PoseStamped, PoseStampedPubSubType>> pose_in;
    std::unique_ptr<Reader<Bool, BoolPubSubType>> enable_in;
    std::unique_ptr<Writer<Twist, TwistPubSubType>> cmd_out;
    SafetyFilter safety;
    RobotPose pose;
    bool have_pose = false, enabled = true, pose_this_tick = false;
    Clock::time_point pose_time{}, taken{};
    RobotState state = RobotState::kNoPolicy;
    uint32_t limits = 0;
    BodyTwist sent{};
  };
  struct Team {
    std::unique_ptr<Reader<ddq_msgs::msg::Layout, ddq_msgs::msg::LayoutPubSubType>> layout_in;
    bool have_layout = false, stopped = true, warned_field = false;
    FieldLayout layout;
    LidarScene scene;
    TeamPilot pilot;
    TeamProgress progress;
  };

  DdqConfig cfg;
  std::unique_ptr<PolicyFeed> feed;
  dds::Participant participant;
  std::unique_ptr<Reader<Bool, BoolPubSubType>> estop_in, reset_in;
  std::unique_ptr<Writer<ddq_msgs::msg::BridgeStatus, ddq_msgs::msg::BridgeStatusPubSubType>>
      status_out;
  std::vector<Robot> robots;
  std::vector<Team> teams;
  std::optional<PolicyUpdate> policy;
  bool estop = false, record_latency = false;
  BridgeCounters counters;
  std::vector<double> latencies_ms;
  Clock::time_point next_status{};
  mutable std::mutex mu;

  Impl(const DdqConfig& c, const DdsDef& ros, std::unique_ptr<PolicyFeed> f, const BridgeOptions& o)
      : cfg(c),
        feed(std::move(f)),
        participant(ros, "ddq-bridge"),
        record_latency(o.record_latency) {
    if (o.teams < 1) throw ConfigError("bridge: --teams must be at least 1");
    estop_in = std::make_unique<Reader<Bool, BoolPubSubType>>(participant, "rt/estop",
                                                              dds::Channel::kRos2, 10);
    reset_in = std::make_unique<Reader<Bool, BoolPubSubType>>(participant, "rt/estop_reset",
                                                              dds::Channel::kRos2, 10);
    status_out = std::make_unique<
        Writer<ddq_msgs::msg::BridgeStatus, ddq_msgs::msg::BridgeStatusPubSubType>>(
        participant, "rt/bridge/status", dds::Channel::kRos2, 10);
    const double radius = cfg.arena.robot_diameter / 2;
    for (int t = 0; t < o.teams; ++t) {
      Team team{nullptr, false, true, false, {}, {}, TeamPilot(cfg.arena, cfg.bridge), {}};
      if (o.layouts.empty()) {
        team.layout_in =
            std::make_unique<Reader<ddq_msgs::msg::Layout, ddq_msgs::msg::LayoutPubSubType>>(
                participant, "rt/team" + std::to_string(t) + "/layout", dds::Channel::kRos2Latched);
      } else {
        team.layout = o.layouts[size_t(t) % o.layouts.size()];
        team.scene = LidarScene(team.layout.rects);
        team.have_layout = true;
        team.progress.layout_generation = 1;
      }
      teams.push_back(std::move(team));
      for (int i = 0; i < kNumRobots; ++i) {
        const std::string name = "robot" + std::to_string(t * kNumRobots + i);
        robots.emplace_back(name, participant, cfg.bridge, radius);
      }
    }
    for (int k : o.disabled) {
      if (k < 0 || k >= int(robots.size()))
        throw ConfigError("bridge: cannot disable robot " + std::to_string(k) + ": there are " +
                          std::to_string(robots.size()) + " robots");
      robots[size_t(k)].enabled = false;
    }
  }

  void TakePolicy() {
    std::optional<PolicyUpdate> u = feed->Poll();
    if (!u) return;
    const auto& layers = u->q->layers();
    std::string bad;
    if (layers.empty() || layers.front().in() != kObsDim)
      bad = "its Q-network does not take the 30-float observation";
    else if (layers.back().out() != u->arena.NumActions())
      bad = "its Q-network's outputs are not its arena's " + std::to_string(u->arena.NumActions()) +
            " actions";
    else if (!AllFinite(*u->q))
      bad = "a non-finite parameter";
    if (!bad.empty()) {
      ++counters.policies_rejected;
      spdlog::warn("bridge: refused policy version {} from {}: {}", u->version, feed->source(),
                   bad);
      return;
    }
    spdlog::info("bridge: policy version {} from {} is in use", u->version, feed->source());
    for (Team& t : teams) t.pilot.set_arena(u->arena);
    policy = std::move(u);
    ++counters.policies;
  }

  // The inputs for every robot: the e-stop and its reset.
  void TakeGlobalInputs() {
    Bool b;
    while (estop_in->Take(&b))
      if (b.data() && !estop) {
        estop = true;
        ++counters.estops;
        spdlog::warn("bridge: e-stop latched: every robot is held at zero until rt/estop_reset");
      }
    while (reset_in->Take(&b))
      if (b.data() && estop) {
        estop = false;
        ++counters.estop_resets;
        spdlog::warn("bridge: e-stop released by rt/estop_reset");
      }
  }

  // Team t's inputs: its robots' enables and poses, and its layout. Taken right before the team
  // is driven, so a pose's latency to its Twist is the team's own work, not the whole fleet's.
  void TakeTeamInputs(size_t t, Clock::time_point now) {
    Bool b;
    for (size_t k = t * kNumRobots; k < (t + 1) * kNumRobots; ++k) {
      Robot& r = robots[k];
      r.pose_this_tick = false;
      while (r.enable_in->Take(&b))
        if (r.enabled != b.data()) {
          r.enabled = b.data();
          spdlog::info("bridge: {} {}", r.name, r.enabled ? "enabled" : "disabled");
        }
      PoseStamped p;
      while (r.pose_in->Take(&p)) {
        if (!PoseFromMessage(p, cfg.arena.field_width, cfg.arena.field_height, &r.pose)) {
          ++counters.poses_invalid;
          continue;
        }
        r.have_pose = r.pose_this_tick = true;
        r.pose_time = now;
        r.taken = Clock::now();
        ++counters.poses;
      }
    }
    Team& team = teams[t];
    if (!team.layout_in) return;
    ddq_msgs::msg::Layout m;
    while (team.layout_in->Take(&m)) {
      FieldLayout f;
      const std::string why = LayoutFromMessage(m, &f);
      if (!why.empty()) {
        ++counters.layouts_invalid;
        spdlog::warn("bridge: refused team {}'s layout: {}", t, why);
        continue;
      }
      ++counters.layouts;
      if (team.have_layout && SameLayout(team.layout, f)) continue;
      team.layout = f;
      team.scene = LidarScene(f.rects);
      team.have_layout = true;
      team.warned_field = false;
      team.pilot.Reset(true);
      const uint64_t generation = team.progress.layout_generation;
      team.progress = {};
      team.progress.layout_generation = generation + 1;
    }
  }

  void Send(Robot& r, const BodyTwist& b) {
    Twist msg;
    msg.linear().x(b.vx);
    msg.linear().y(b.vy);
    msg.angular().z(b.w);
    r.cmd_out->Write(msg);
    r.sent = b;
    ++counters.commands;
    if (record_latency && r.pose_this_tick)
      latencies_ms.push_back(1e3 * Seconds(Clock::now() - r.taken));
  }

  RobotState TeamState(Team& team, size_t first, Clock::time_point now) {
    if (estop) return RobotState::kEstop;
    if (!policy) return RobotState::kNoPolicy;
    if (!team.have_layout) return RobotState::kNoLayout;
    if (std::abs(team.layout.width - policy->arena.field_width) > 1e-3 ||
        std::abs(team.layout.height - policy->arena.field_height) > 1e-3) {
      if (!team.warned_field) {
        team.warned_field = true;
        ++counters.layouts_invalid;
        spdlog::warn("bridge: team {}'s field is {} x {} m, the policy's {} x {} m: holding it",
                     first / kNumRobots, team.layout.width, team.layout.height,
                     policy->arena.field_width, policy->arena.field_height);
      }
      return RobotState::kNoLayout;
    }
    for (size_t i = first; i < first + kNumRobots; ++i) {
      if (!robots[i].have_pose) return RobotState::kNoPose;
      if (Seconds(now - robots[i].pose_time) > cfg.bridge.pose_timeout)
        return RobotState::kStalePose;
    }
    const int max = cfg.bridge.max_decisions;
    if (max > 0 && team.pilot.decisions() >= max && team.pilot.DecisionDue())
      return RobotState::kFinished;
    return RobotState::kDriving;
  }

  void DriveTeams(Clock::time_point now) {
    for (size_t t = 0; t < teams.size(); ++t) {
      TakeTeamInputs(t, now);
      Team& team = teams[t];
      const size_t first = t * kNumRobots;
      const RobotState state = TeamState(team, first, now);
      if (state != RobotState::kDriving) {
        if (state == RobotState::kStalePose && !team.stopped) {
          ++counters.stale_stops;
          spdlog::warn("bridge: team {} stopped: a pose is older than {:.2f} s", t,
                       cfg.bridge.pose_timeout);
        }
        if (state == RobotState::kFinished) team.progress.finished = true;
        // The robots are stopped: the next decision starts them from rest.
        if (state != RobotState::kFinished) team.pilot.Reset(false);
        team.stopped = true;
        for (size_t i = first; i < first + kNumRobots; ++i) {
          robots[i].state = robots[i].enabled ? state : RobotState::kDisabled;
          robots[i].limits = 0;
          Send(robots[i], robots[i].safety.Stop());
        }
        continue;
      }
      team.stopped = false;
      if (team.pilot.DecisionDue()) {
        std::array<Vec2, kNumRobots> pos;
        for (int i = 0; i < kNumRobots; ++i)
          pos[size_t(i)] = robots[first + size_t(i)].pose.position;
        team.pilot.Decide(*policy->q, pos, team.layout, team.scene);
        if (team.pilot.decisions() == 1) team.progress.first_decision = now;
        team.progress.decisions = team.pilot.decisions();
        ++counters.decisions;
      }
      const std::array<Vec2, kNumRobots> v = team.pilot.Advance();
      for (int i = 0; i < kNumRobots; ++i) {
        Robot& r = robots[first + size_t(i)];
        if (!r.enabled) {
          r.state = RobotState::kDisabled;
          team.pilot.Halt(i);
          Send(r, r.safety.Stop());
          continue;
        }
        BodyTwist out;
        if (!r.safety.Filter(v[size_t(i)], r.pose, team.layout, &out, &r.limits)) {
          r.state = RobotState::kFault;
          ++counters.faults;
          team.pilot.Halt(i);
          spdlog::error("bridge: {}: a non-finite command was computed; sending zero", r.name);
        } else {
          r.state = RobotState::kDriving;
          if (r.limits) ++counters.limited;
        }
        Send(r, out);
      }
    }
  }

  void PublishStatus(Clock::time_point now) {
    if (now < next_status) return;
    next_status = now + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(1.0 / cfg.bridge.status_hz));
    ddq_msgs::msg::BridgeStatus s;
    StampNow(&s.header());
    s.policy_source(feed->source());
    s.policy_valid(policy.has_value());
    if (policy) {
      s.policy_version(policy->version);
      s.policy_sha256(policy->sha256);
    }
    s.estop(estop);
    s.ticks(counters.ticks);
    s.decisions(counters.decisions);
    s.poses_invalid(counters.poses_invalid);
    s.layouts_invalid(counters.layouts_invalid);
    s.policies_rejected(counters.policies_rejected + feed->rejected());
    for (const Robot& r : robots) {
      ddq_msgs::msg::RobotStatus rs;
      rs.name(r.name);
      rs.state(uint8_t(r.state));
      rs.enabled(r.enabled);
      rs.pose_age(r.have_pose ? Seconds(now - r.pose_time) : -1.0);
      rs.limits(r.limits);
      rs.command().linear().x(r.sent.vx);
      rs.command().linear().y(r.sent.vy);
      rs.command().angular().z(r.sent.w);
      s.robots().push_back(rs);
    }
    status_out->Write(s);
  }

  void Tick() {
    const auto now = Clock::now();
    TakePolicy();
    TakeGlobalInputs();
    DriveTeams(now);
    ++counters.ticks;
    PublishStatus(now);
  }

  void StopAll(double seconds) {
    for (Robot& r : robots) {
      r.state = RobotState::kFault;
      r.pose_this_tick = false;  // not a pose's answer: no latency sample
      Send(r, r.safety.Stop());
    }
    // One deadline for the whole fleet, not `seconds` per robot.
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(seconds));
    for (Robot& r : robots) {
      const double left = std::max(0.0, Seconds(end - Clock::now()));
      const int32_t s = int32_t(left);
      r.cmd_out->get()->wait_for_acknowledgments(
          eprosima::fastrtps::Duration_t(s, uint32_t((left - s) * 1e9)));
    }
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
  impl_->robots.at(size_t(robot)).enabled = on;
}

void BridgeNode::ResetEstop() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  if (impl_->estop) ++impl_->counters.estop_resets;
  impl_->estop = false;
}

TeamProgress BridgeNode::progress(int team) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->teams.at(size_t(team)).progress;
}

BridgeCounters BridgeNode::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  BridgeCounters c = impl_->counters;
  c.policies_rejected += impl_->feed->rejected();
  c.malformed = impl_->estop_in->malformed() + impl_->reset_in->malformed();
  for (const auto& r : impl_->robots)
    c.malformed += r.pose_in->malformed() + r.enable_in->malformed();
  for (const auto& t : impl_->teams)
    if (t.layout_in) c.malformed += t.layout_in->malformed();
  return c;
}

bool BridgeNode::estop() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->estop;
}

uint64_t BridgeNode::policy_version() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->policy ? impl_->policy->version : 0;
}

std::vector<double> BridgeNode::TakeLatenciesMs() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<double> out;
  out.swap(impl_->latencies_ms);
  return out;
}

int BridgeNode::robots() const { return int(impl_->robots.size()); }

}  // namespace ddq
