#include "core/base/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace ddq {
namespace {

constexpr float kQuarter = std::numbers::pi_v<float> / 4;

TEST(Geometry, RayHitsAxisAlignedBoxFace) {
  const Obb box{{2, 1.5f}, {0.3f, 0.2f}, 0};
  EXPECT_NEAR(RayObb({1, 1.5f}, {1, 0}, box), 0.7f, 1e-6f);
  EXPECT_NEAR(RayObb({2, 0.5f}, {0, 1}, box), 0.8f, 1e-6f);
  EXPECT_TRUE(std::isinf(RayObb({1, 1.5f}, {-1, 0}, box)));  // pointing away
  EXPECT_TRUE(std::isinf(RayObb({1, 2.0f}, {1, 0}, box)));   // passes above
  EXPECT_EQ(RayObb({2, 1.5f}, {1, 0}, box), 0.0f);           // starts inside
}

TEST(Geometry, RayHitsRotatedBoxCornerAndFace) {
  const Obb box{{2, 1.5f}, {0.2f, 0.2f}, kQuarter};
  // Along +x the first thing hit is the corner at 0.2 * sqrt(2) from the centre.
  EXPECT_NEAR(RayObb({1, 1.5f}, {1, 0}, box), 1.0f - 0.2f * std::numbers::sqrt2_v<float>, 1e-5f);
  // Along the diagonal through the centre the face is 0.2 away from the centre.
  const float s = std::sqrt(0.5f);
  EXPECT_NEAR(RayObb({1.5f, 1.0f}, {s, s}, box), 0.5f * std::numbers::sqrt2_v<float> - 0.2f, 1e-5f);
}

TEST(Geometry, FieldWalls) {
  EXPECT_NEAR(RayFieldWalls({1, 1}, {1, 0}, 4, 3), 3.0f, 1e-6f);
  EXPECT_NEAR(RayFieldWalls({1, 1}, {0, -1}, 4, 3), 1.0f, 1e-6f);
  const float s = std::sqrt(0.5f);
  EXPECT_NEAR(RayFieldWalls({1, 1}, {-s, s}, 4, 3), std::numbers::sqrt2_v<float>, 1e-5f);
}

TEST(Geometry, PointDistanceAndOverlap) {
  const Obb a{{0, 0}, {1, 0.5f}, 0};
  EXPECT_NEAR(PointObbDistance({2, 0}, a), 1.0f, 1e-6f);
  EXPECT_NEAR(PointObbDistance({2, 1.5f}, a), std::sqrt(2.0f), 1e-6f);
  EXPECT_EQ(PointObbDistance({0.5f, 0.1f}, a), 0.0f);
  const Obb b{{2.5f, 0}, {1, 0.5f}, 0};  // gap of 0.5 along x
  EXPECT_FALSE(ObbsOverlap(a, b, 0));
  EXPECT_FALSE(ObbsOverlap(a, b, 0.49f));
  EXPECT_TRUE(ObbsOverlap(a, b, 0.51f));
  const Obb c{{1.9f, 0}, {1, 0.5f}, kQuarter};
  EXPECT_TRUE(ObbsOverlap(a, c, 0));
}

}  // namespace
}  // namespace ddq
