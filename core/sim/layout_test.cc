#include "core/sim/layout.h"

#include <gtest/gtest.h>

#include <cmath>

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
    const auto rects = StaticRects(l);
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
