#include "bench/arena_bench.h"

#include <box2d/box2d.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <memory>

#include "core/base/rng.h"
#include "core/sim/vec_arena.h"

namespace ddq::bench {
namespace {

using Clock = std::chrono::steady_clock;

// The floor: the same bodies, substeps and 48 Box2D ray casts per decision, and nothing else
// (no observation, reward, contact bookkeeping or resets).
class RawScene {
 public:
  RawScene(const ArenaDef& d, const Layout& l) : def_(d), world_(b2Vec2(0, 0)) {
    world_.SetAllowSleeping(false);
    const float W = float(d.field_width), H = float(d.field_height), t = float(d.wall_thickness);
    b2BodyDef wd;
    b2Body* walls = world_.CreateBody(&wd);
    const b2Vec2 c[4] = {{W / 2, -t / 2}, {W / 2, H + t / 2}, {-t / 2, H / 2}, {W + t / 2, H / 2}};
    const b2Vec2 h[4] = {
        {W / 2 + t, t / 2}, {W / 2 + t, t / 2}, {t / 2, H / 2 + t}, {t / 2, H / 2 + t}};
    for (int k = 0; k < 4; ++k) {
      b2PolygonShape s;
      s.SetAsBox(h[k].x, h[k].y, c[k], 0);
      walls->CreateFixture(&s, 0);
    }
    for (const Obb& r : StaticRects(l)) {
      if (!Present(r)) continue;
      b2BodyDef bd;
      bd.position.Set(r.center.x, r.center.y);
      bd.angle = r.angle;
      b2PolygonShape s;
      s.SetAsBox(r.half.x, r.half.y);
      world_.CreateBody(&bd)->CreateFixture(&s, 0);
    }
    for (int i = 0; i < kNumRobots; ++i) {
      b2BodyDef bd;
      bd.type = b2_dynamicBody;
      bd.fixedRotation = true;
      bd.position.Set(l.starts[i].x, l.starts[i].y);
      robots_[i] = world_.CreateBody(&bd);
      b2CircleShape s;
      s.m_radius = float(d.robot_diameter) / 2;
      robots_[i]->CreateFixture(&s, 1.0f);
    }
  }
  float Decide(const int* actions) {
    for (int s = 0; s < def_.substeps; ++s) {
      for (int i = 0; i < kNumRobots; ++i) {
        const Vec2 a = ActionAcceleration(def_, actions[i]);
        robots_[i]->SetLinearVelocity(b2Vec2(0.3f * a.x, 0.3f * a.y));
      }
      world_.Step(float(def_.SubstepDt()), def_.velocity_iterations, def_.position_iterations);
    }
    float sum = 0;
    for (int i = 0; i < kNumRobots; ++i) {
      const b2Vec2 p = robots_[i]->GetPosition();
      for (int k = 0; k < kNumLidarRays; ++k) {
        const float th = 6.2831853f * k / kNumLidarRays;
        Hit hit;
        world_.RayCast(&hit, p, p + float(def_.lidar_range) * b2Vec2(std::cos(th), std::sin(th)));
        sum += hit.fraction;
      }
    }
    return sum;
  }

 private:
  struct Hit : b2RayCastCallback {
    float fraction = 1;
    float ReportFixture(b2Fixture* f, const b2Vec2&, const b2Vec2&, float fr) override {
      if (f->GetBody()->GetType() == b2_dynamicBody) return -1;
      fraction = fr;
      return fr;
    }
  };
  ArenaDef def_;
  b2World world_;
  b2Body* robots_[kNumRobots];
};

std::vector<int> RandomActions(const ArenaDef& d, size_t n, uint64_t seed) {
  Rng rng(seed);
  std::vector<int> a(n);
  for (auto& x : a) x = int(rng.Below(d.NumActions()));
  return a;
}

// Decision steps per second of a VecArena with `m` arenas on one thread.
double ArenaRate(const ArenaDef& d, int m, int rounds, uint64_t seed) {
  VecArena vec(d, m, seed, 1);
  const auto actions = RandomActions(d, size_t(m) * kNumRobots * 64, seed);
  VecStep out;
  const auto t0 = Clock::now();
  for (int r = 0; r < rounds; ++r) vec.Step(&actions[size_t(r % 64) * m * kNumRobots], &out);
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  return double(rounds) * m / secs;
}

double RawRate(const ArenaDef& d, int m, int rounds, uint64_t seed) {
  std::vector<std::unique_ptr<RawScene>> scenes;
  std::vector<uint64_t> episode(m, 0);
  for (int i = 0; i < m; ++i)
    scenes.push_back(std::make_unique<RawScene>(d, GenerateLayout(d, MixSeed(seed, i, 0))));
  const auto actions = RandomActions(d, size_t(m) * kNumRobots * 64, seed);
  volatile float sink = 0;
  const auto t0 = Clock::now();
  for (int r = 0; r < rounds; ++r)
    for (int i = 0; i < m; ++i)
      sink = sink + scenes[i]->Decide(&actions[(size_t(r % 64) * m + i) * kNumRobots]);
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  return double(rounds) * m / secs;
}

// Microseconds to draw one layout (GenerateLayout, every check included): the mean over `n`
// seeds and the slowest one. An arena pays it once per episode, inside ArenaRate's figure.
std::pair<double, double> GenerationCost(const ArenaDef& d, int n, uint64_t seed) {
  double total = 0, worst = 0;
  volatile float sink = 0;
  for (int k = 0; k < n; ++k) {
    const auto t0 = Clock::now();
    const Layout l = GenerateLayout(d, MixSeed(seed, 0x47454Eu /* "GEN" */, uint64_t(k)));
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
    sink = sink + l.boxes[0].center.x;
    total += us, worst = std::max(worst, us);
  }
  return {total / n, worst};
}

// Nanoseconds for one decision's worth of lidar (3 robots x 16 rays) by each method.
std::pair<double, double> LidarCost(const ArenaDef& d, int reps) {
  Arena arena(d);
  arena.Reset(MixSeed(7, 7, 7));
  float out[kNumLidarRays];
  float sink = 0;
  auto time = [&](bool box2d) {
    const auto t0 = Clock::now();
    for (int r = 0; r < reps; ++r)
      for (int i = 0; i < kNumRobots; ++i) {
        box2d ? arena.LidarBox2d(arena.position(i), out)
              : arena.LidarAnalytic(arena.position(i), out);
        sink += out[r % kNumLidarRays];
      }
    return std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / reps;
  };
  const double analytic = time(false), box2d = time(true);
  if (sink == -1) spdlog::info("unreachable");
  return {analytic, box2d};
}

}  // namespace

nlohmann::json RunArenaBench(const DdqConfig& cfg, const ArenaBenchOptions& opts) {
  const int m = opts.arenas, rounds = std::max(1, opts.decisions / m);
  ArenaDef analytic = cfg.arena, box2d = cfg.arena;
  analytic.lidar = LidarMethod::kAnalytic;
  box2d.lidar = LidarMethod::kBox2d;
  spdlog::info("bench arena: {} arenas, {} rounds, {} substeps", m, rounds, cfg.arena.substeps);
  // Warm up caches and the allocator once, then measure each loop.
  ArenaRate(cfg.arena, m, std::max(1, rounds / 10), cfg.run.seed);
  const double raw = RawRate(cfg.arena, m, rounds, cfg.run.seed);
  const double fast = ArenaRate(analytic, m, rounds, cfg.run.seed);
  const double slow = ArenaRate(box2d, m, rounds, cfg.run.seed);
  const auto [lidar_analytic_ns, lidar_box2d_ns] = LidarCost(cfg.arena, 20000);
  const auto [generation_us, generation_worst_us] = GenerationCost(cfg.arena, 2000, cfg.run.seed);
  const bool is_analytic = cfg.arena.lidar == LidarMethod::kAnalytic;
  return {
      {"arenas", m},
      {"decisions", int64_t(rounds) * m},
      {"substeps", cfg.arena.substeps},
      {"lidar", Name(cfg.arena.lidar)},
      {"steps_per_second", is_analytic ? fast : slow},
      {"raw_steps_per_second", raw},
      {"cost_ratio", raw / (is_analytic ? fast : slow)},
      {"steps_per_second_analytic_lidar", fast},
      {"steps_per_second_box2d_lidar", slow},
      {"cost_ratio_box2d_lidar", raw / slow},
      {"lidar_ns_per_decision_analytic", lidar_analytic_ns},
      {"lidar_ns_per_decision_box2d", lidar_box2d_ns},
      {"lidar_speedup", lidar_box2d_ns / lidar_analytic_ns},
      {"layout_generation_us", generation_us},
      {"layout_generation_worst_us", generation_worst_us},
      // The share of an episode's time (episode_steps decisions at steps_per_second) that its
      // layout costs.
      {"layout_generation_share",
       generation_us * 1e-6 * (is_analytic ? fast : slow) / cfg.arena.episode_steps},
  };
}

}  // namespace ddq::bench
