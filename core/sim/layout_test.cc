#include "core/sim/layout.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/base/rng.h"

namespace ddq {
namespace {

bool RectInsideField(const ArenaDef& d, const Obb& r) {
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2) {
      const Vec2 c = r.center + Rotate({sx * r.half.x, sy * r.half.y}, r.angle);
      if (c.x < 0 || c.y < 0 || c.x > d.field_width || c.y > d.field_height) return false;
    }
  return true;
}

TEST(Layout, TenThousandRandomLayoutsAreValid) {
  const ArenaDef d = DefaultArenaDef();
  const float r = float(d.robot_diameter) / 2;
  int size_count[3] = {0, 0, 0};
  for (int k = 0; k < 10000; ++k) {
    const Layout l = GenerateLayout(d, MixSeed(12345, uint64_t(k)));
    ASSERT_EQ(CheckLayout(d, l), "") << "layout " << k;
    // Independent checks of the same properties, not via CheckLayout.
    ASSERT_EQ(l.family, ObstacleFamily::kGate);
    ASSERT_EQ(ObstacleCount(l), 2);
    std::vector<Obb> rects;
    for (const Obb& rect : StaticRects(l))
      if (Present(rect)) rects.push_back(rect);
    ASSERT_EQ(rects.size(), 4u);
    for (size_t a = 0; a < rects.size(); ++a) {
      ASSERT_TRUE(RectInsideField(d, rects[a])) << "layout " << k << " rect " << a;
      for (size_t b = a + 1; b < rects.size(); ++b)
        ASSERT_FALSE(ObbsOverlap(rects[a], rects[b], 0)) << "layout " << k;
    }
    for (int i = 0; i < kNumRobots; ++i)
      for (const Obb& rect : rects) {
        ASSERT_GE(PointObbDistance(l.starts[i], rect), r - 1e-4f) << "layout " << k;
        ASSERT_GE(PointObbDistance(l.targets[i], rect), r - 1e-4f) << "layout " << k;
      }
    // The gate keeps exactly obstacle_gap of clear space between the obstacles.
    const float gap =
        Distance(l.obstacles[0].center, l.obstacles[1].center) - float(d.obstacle_length);
    ASSERT_NEAR(gap, d.obstacle_gap, 1e-4);
    const float box_gap = Distance(l.boxes[0].center, l.boxes[1].center);
    ASSERT_GE(box_gap, d.min_box_distance - 1e-4);
    ASSERT_LE(box_gap, d.max_box_distance + 1e-4);
    for (int b = 0; b < kNumBoxes; ++b) ++size_count[l.box_size[b]];
  }
  // All three of the paper's box sizes occur.
  for (int s = 0; s < 3; ++s) EXPECT_GT(size_count[s], 4000) << "size " << s;
}

TEST(Layout, SameSeedSameLayout) {
  const ArenaDef d = DefaultArenaDef();
  const Layout a = GenerateLayout(d, 77), b = GenerateLayout(d, 77), c = GenerateLayout(d, 78);
  EXPECT_EQ(a.boxes[0].center.x, b.boxes[0].center.x);
  EXPECT_EQ(a.starts[2].y, b.starts[2].y);
  EXPECT_NE(a.boxes[0].center.x, c.boxes[0].center.x);
}

TEST(Layout, GraspPointsSitAroundTheBox) {
  const ArenaDef d = DefaultArenaDef();
  const Obb box{{2, 1.5f}, {0.29f, 0.215f}, 0};
  const auto g = GraspPoints(d, box);
  const float off = 0.215f + 0.04f + float(d.grasp_standoff);
  EXPECT_NEAR(g[0].x, 2.0f, 1e-6f);
  EXPECT_NEAR(g[0].y, 1.5f + off, 1e-6f);
  EXPECT_NEAR(g[1].x, 2.0f - 0.145f, 1e-6f);
  EXPECT_NEAR(g[2].y, 1.5f - off, 1e-6f);
  for (const Vec2& p : g) EXPECT_NEAR(PointObbDistance(p, box), 0.04f + d.grasp_standoff, 1e-5f);
}

TEST(Layout, CheckLayoutRejectsBadLayouts) {
  const ArenaDef d = DefaultArenaDef();
  Layout l = GenerateLayout(d, 5);
  Layout overlap = l;
  overlap.obstacles[0] = overlap.boxes[0];
  EXPECT_NE(CheckLayout(d, overlap), "");
  Layout outside = l;
  outside.boxes[1].center = {-1, -1};
  EXPECT_NE(CheckLayout(d, outside), "");
  Layout buried = l;
  buried.targets[2] = buried.boxes[0].center;
  EXPECT_NE(CheckLayout(d, buried).find("target 2"), std::string::npos);
  // A target walled in by the four static rects is unreachable.
  Layout walled = l;
  const Vec2 t = {1.0f, 1.0f};
  walled.targets = {Vec2{3.5f, 2.5f}, Vec2{3.5f, 2.7f}, t};
  walled.boxes[0] = {{1.0f, 1.25f}, {0.3f, 0.1f}, 0};
  walled.boxes[1] = {{1.0f, 0.75f}, {0.3f, 0.1f}, 0};
  walled.obstacles[0] = {{0.75f, 1.0f}, {0.05f, 0.14f}, 0};
  walled.obstacles[1] = {{1.25f, 1.0f}, {0.05f, 0.14f}, 0};
  walled.starts = {Vec2{3.0f, 2.0f}, Vec2{3.2f, 2.0f}, Vec2{3.4f, 2.0f}};
  EXPECT_NE(CheckLayout(d, walled).find("unreachable"), std::string::npos)
      << CheckLayout(d, walled);
}

// The paper's world as it was before the families existed: the first default layouts, their
// boxes then obstacles as (cx, cy, half_x, half_y, angle). Gate-only configs draw no family, so
// these stay the study's layouts. The numbers were printed by the generator of commit 6f9191f,
// which had only the gate; 1e-4 allows for FMA contraction, while a change in the draws moves
// every body by far more.
TEST(Layout, ThePapersWorldIsTheOneItAlwaysWas) {
  const ArenaDef d = DefaultArenaDef();
  const float want[3][20] = {{2.47527f, 1.82559f, 0.29000f, 0.21500f, 2.60703f, 0.67322f, 1.51980f,
                              0.42500f, 0.21500f, 1.68792f, 1.92916f, 0.34382f, 0.15000f, 0.07500f,
                              1.74914f, 1.71628f, 1.52479f, 0.15000f, 0.07500f, 1.74914f},
                             {1.06679f, 0.56929f, 0.42500f, 0.21500f, 1.44519f, 0.86903f, 2.37780f,
                              0.42500f, 0.21500f, 0.51738f, 2.20858f, 1.87843f, 0.15000f, 0.07500f,
                              0.32649f, 3.34519f, 2.26330f, 0.15000f, 0.07500f, 0.32649f},
                             {2.93459f, 1.12774f, 0.43500f, 0.28750f, 1.04754f, 1.34486f, 1.95873f,
                              0.42500f, 0.21500f, 0.97106f, 0.60696f, 0.67597f, 0.15000f, 0.07500f,
                              0.36899f, 1.72619f, 1.10878f, 0.15000f, 0.07500f, 0.36899f}};
  for (int k = 0; k < 3; ++k) {
    const Layout g = GenerateLayout(d, MixSeed(99, uint64_t(k)));
    EXPECT_EQ(g.family, ObstacleFamily::kGate);
    EXPECT_EQ(ObstacleCount(g), 2);
    const Obb parts[4] = {g.boxes[0], g.boxes[1], g.obstacles[0], g.obstacles[1]};
    for (int r = 0; r < 4; ++r) {
      const float got[5] = {parts[r].center.x, parts[r].center.y, parts[r].half.x, parts[r].half.y,
                            parts[r].angle};
      for (int v = 0; v < 5; ++v)
        EXPECT_NEAR(got[v], want[k][r * 5 + v], 1e-4f) << "layout " << k << " rect " << r;
    }
  }
}

ArenaDef WideWorld() {
  ArenaDef d = DefaultArenaDef();
  d.family_gate = 1, d.family_wall = 1, d.family_blocks = 1, d.family_none = 0.5;
  d.box_size_jitter = 0.2;
  d.min_box_distance = 1.0, d.max_box_distance = 3.2;
  return d;
}

// The wall family: two pieces on one line, a door of door_width_min..max between them, and the
// door the only way through: with a block in the door the targets are cut off.
void ExpectOneDoor(const ArenaDef& d, const Layout& l, int k) {
  ASSERT_EQ(ObstacleCount(l), 2) << "layout " << k;
  const Obb &a = l.obstacles[0], &b = l.obstacles[1];
  const Vec2 ua = Rotate({1, 0}, a.angle), ub = Rotate({1, 0}, b.angle);
  ASSERT_NEAR(Dot(ua, ub), -1.0f, 1e-4f) << "layout " << k;  // they point away from the door
  const Vec2 inner_a = a.center - a.half.x * ua, inner_b = b.center - b.half.x * ub;
  const float door = Distance(inner_a, inner_b);
  ASSERT_GE(door, d.door_width_min - 1e-3) << "layout " << k;
  ASSERT_LE(door, d.door_width_max + 1e-3) << "layout " << k;
  Layout shut = l;
  // A plug 1 mm short of each piece: no robot fits past it, and it touches neither.
  shut.obstacles[2] = {0.5f * (inner_a + inner_b), {door / 2 - 0.001f, a.half.y}, a.angle};
  ASSERT_NE(CheckLayout(d, shut).find("unreachable"), std::string::npos)
      << "layout " << k << ": " << CheckLayout(d, shut);
}

TEST(Layout, TheWideWorldDrawsEveryFamilyAndEveryLayoutIsValid) {
  const ArenaDef d = WideWorld();
  int family_count[4] = {0, 0, 0, 0};
  for (int k = 0; k < 2000; ++k) {
    const Layout l = GenerateLayout(d, MixSeed(777, uint64_t(k)));
    ASSERT_EQ(CheckLayout(d, l), "") << "layout " << k;
    ASSERT_LT(int(l.family), 4);
    ++family_count[int(l.family)];
    const int n = ObstacleCount(l);
    for (int o = 0; o < kMaxObstacles; ++o)
      ASSERT_EQ(Present(l.obstacles[size_t(o)]), o < n) << "present ones first, layout " << k;
    switch (l.family) {
      case ObstacleFamily::kGate:
        ASSERT_EQ(n, 2);
        break;
      case ObstacleFamily::kWall:
        ExpectOneDoor(d, l, k);
        break;
      case ObstacleFamily::kBlocks:
        ASSERT_GE(n, d.blocks_min);
        ASSERT_LE(n, d.blocks_max);
        for (int o = 0; o < n; ++o) {
          const Obb& r = l.obstacles[size_t(o)];
          ASSERT_GE(2 * r.half.x, d.block_length_min - 1e-4);
          ASSERT_LE(2 * r.half.x, d.block_length_max + 1e-4);
          ASSERT_LE(2 * r.half.y, d.block_width_max + 1e-4);
        }
        break;
      default:
        ASSERT_EQ(n, 0);
    }
    for (int b = 0; b < kNumBoxes; ++b) {
      const float lengths[3] = {0.58f, 0.85f, 0.87f};
      const float len = 2 * l.boxes[size_t(b)].half.x;
      const float nominal = lengths[l.box_size[size_t(b)]];
      ASSERT_GE(len, nominal * 0.8f - 1e-4f);
      ASSERT_LE(len, nominal * 1.2f + 1e-4f);
    }
  }
  // Weights 1 : 1 : 1 : 0.5 of 2,000 layouts; the rejection rate differs by family, so only
  // "each is common" is asserted.
  for (int f = 0; f < 4; ++f) EXPECT_GT(family_count[f], 150) << Name(ObstacleFamily(f));
  // Member by member: Layout has padding after `family`, whose bytes nothing sets (a memcmp of
  // the whole struct failed now and then in the clang ASan tree).
  const Layout a = GenerateLayout(d, 4242), b = GenerateLayout(d, 4242);
  auto same = [](const auto& x, const auto& y) { return std::memcmp(&x, &y, sizeof(x)) == 0; };
  EXPECT_TRUE(same(a.boxes, b.boxes) && same(a.box_size, b.box_size) &&
              same(a.obstacles, b.obstacles) && a.family == b.family && same(a.starts, b.starts) &&
              same(a.targets, b.targets))
      << "the same seed, the same layout";
}

TEST(Layout, OneFamilyAloneIsAllThereIs) {
  ArenaDef d = DefaultArenaDef();
  d.family_gate = 0, d.family_wall = 1, d.door_width_min = 0.7, d.door_width_max = 1.0;
  for (int k = 0; k < 300; ++k) {
    const Layout l = GenerateLayout(d, MixSeed(31, uint64_t(k)));
    ASSERT_EQ(l.family, ObstacleFamily::kWall);
    ExpectOneDoor(d, l, k);
  }
  d.family_wall = 0, d.family_none = 1;
  EXPECT_EQ(ObstacleCount(GenerateLayout(d, 5)), 0);
}

TEST(Layout, DistanceFieldIsGeodesic) {
  const ArenaDef d = DefaultArenaDef();
  Layout l = GenerateLayout(d, 3);
  // Open field far from everything: the geodesic distance is close to the straight line.
  l.boxes[0] = {{0.5f, 2.6f}, {0.1f, 0.1f}, 0};
  l.boxes[1] = {{3.5f, 2.6f}, {0.1f, 0.1f}, 0};
  l.obstacles[0] = {{0.3f, 0.3f}, {0.05f, 0.05f}, 0};
  l.obstacles[1] = {{3.7f, 0.3f}, {0.05f, 0.05f}, 0};
  FreeSpaceGrid grid(d, l, 0.03f, 0.04f);
  const auto field = grid.DistanceField({1.0f, 1.5f});
  int ix, iy;
  grid.CellOf({2.5f, 1.5f}, &ix, &iy);
  const float f = field[size_t(iy) * grid.nx() + ix];
  EXPECT_NEAR(f, 1.5f, 0.05f);
}

}  // namespace
}  // namespace ddq
