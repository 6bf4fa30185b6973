// Small 2-D geometry kit for the arena: vectors, oriented rectangles, ray casts.
// Units are metres and radians throughout. float matches Box2D's own precision.
#pragma once

#include <cmath>

namespace ddq {

struct Vec2 {
  float x = 0, y = 0;
};
inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 operator*(float s, Vec2 a) { return {s * a.x, s * a.y}; }
inline float Dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline float Length(Vec2 a) { return std::sqrt(Dot(a, a)); }
inline float Distance(Vec2 a, Vec2 b) { return Length(a - b); }
inline Vec2 Rotate(Vec2 v, float angle) {
  const float c = std::cos(angle), s = std::sin(angle);
  return {c * v.x - s * v.y, s * v.x + c * v.y};
}

// An oriented rectangle: centre, half extents along its local axes, rotation.
// `half.x` is along the local x axis (a box's length), `half.y` its width.
struct Obb {
  Vec2 center;
  Vec2 half;
  float angle = 0;
};

// A rectangle slot that holds a body: one with a positive size. An absent slot (a layout's
// unused obstacle places) is all zero.
inline bool Present(const Obb& r) { return r.half.x > 0 && r.half.y > 0; }

// Distance from a point to the rectangle (0 inside).
float PointObbDistance(Vec2 p, const Obb& box);

// True if the two rectangles, each grown by `clearance / 2` on every side, overlap
// (separating-axis test). With clearance 0 this is plain overlap.
bool ObbsOverlap(const Obb& a, const Obb& b, float clearance);

// Distance along a unit ray from `origin` in direction `dir` to the rectangle's boundary,
// or +inf when the ray misses. 0 when the origin is inside.
float RayObb(Vec2 origin, Vec2 dir, const Obb& box);

// Distance along a unit ray from a point inside the axis-aligned field [0,w]x[0,h]
// to its boundary.
float RayFieldWalls(Vec2 origin, Vec2 dir, float width, float height);

}  // namespace ddq
