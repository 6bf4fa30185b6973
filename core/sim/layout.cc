#include "core/sim/layout.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <stdexcept>

#include "core/base/rng.h"

namespace ddq {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
// Clearance (metres) a start or target disc keeps from bodies other than its own box.
constexpr float kPointClearance = 0.02f;
// Free-space grid used to prove reachability: 3 cm cells, robot radius inflation.
constexpr float kCheckCell = 0.03f;

Vec2 BoxSize(const ArenaDef& d, int size) {
  switch (size) {
    case 0:
      return {float(d.box_small_length), float(d.box_small_width)};
    case 1:
      return {float(d.box_medium_length), float(d.box_medium_width)};
    default:
      return {float(d.box_big_length), float(d.box_big_width)};
  }
}

bool InsideField(const ArenaDef& d, const Obb& r, float clearance) {
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2) {
      const Vec2 c = r.center + Rotate({sx * r.half.x, sy * r.half.y}, r.angle);
      if (c.x < clearance || c.y < clearance || c.x > d.field_width - clearance ||
          c.y > d.field_height - clearance)
        return false;
    }
  return true;
}

float WallDistance(const ArenaDef& d, Vec2 p) {
  return std::min({p.x, p.y, float(d.field_width) - p.x, float(d.field_height) - p.y});
}

// Empty if the disc of radius r at p is clear of the walls and of every rect but `own`.
std::string CheckDisc(const ArenaDef& d, const Layout& l, Vec2 p, float r, int own_box,
                      const char* what, int index) {
  const std::string name = std::string(what) + " " + std::to_string(index);
  if (WallDistance(d, p) < r) return name + " is outside the field";
  const auto rects = StaticRects(l);
  for (int k = 0; k < int(rects.size()); ++k) {
    if (!Present(rects[k])) continue;
    const float need = (k == own_box) ? r : r + kPointClearance;
    if (PointObbDistance(p, rects[k]) < need - 1e-4f)
      return name + " overlaps " + (k < kNumBoxes ? "box " : "obstacle ") +
             std::to_string(k < kNumBoxes ? k : k - kNumBoxes);
  }
  return "";
}

}  // namespace

const char* Name(ObstacleFamily f) {
  switch (f) {
    case ObstacleFamily::kGate:
      return "gate";
    case ObstacleFamily::kWall:
      return "wall";
    case ObstacleFamily::kBlocks:
      return "blocks";
    case ObstacleFamily::kNone:
      return "none";
    case ObstacleFamily::kFile:
      break;
  }
  return "file";
}

int ObstacleCount(const Layout& l) {
  return int(std::count_if(l.obstacles.begin(), l.obstacles.end(), Present));
}

std::array<Obb, kNumBoxes + kMaxObstacles> StaticRects(const Layout& l) {
  std::array<Obb, kNumBoxes + kMaxObstacles> out{};
  out[0] = l.boxes[0];
  out[1] = l.boxes[1];
  for (int k = 0; k < kMaxObstacles; ++k) out[size_t(kNumBoxes + k)] = l.obstacles[size_t(k)];
  return out;
}

std::array<Vec2, 3> GraspPoints(const ArenaDef& d, const Obb& box) {
  const float off = box.half.y + float(d.robot_diameter) / 2 + float(d.grasp_standoff);
  const Vec2 local[3] = {{0, off}, {-box.half.x / 2, -off}, {box.half.x / 2, -off}};
  std::array<Vec2, 3> out;
  for (int i = 0; i < 3; ++i) out[i] = box.center + Rotate(local[i], box.angle);
  return out;
}

namespace {
// Everything CheckLayout checks except reachability.
std::string CheckGeometry(const ArenaDef& d, const Layout& l) {
  const auto rects = StaticRects(l);
  for (int k = 0; k < int(rects.size()); ++k) {
    if (!Present(rects[k])) continue;
    const std::string name =
        (k < kNumBoxes ? "box " : "obstacle ") + std::to_string(k < kNumBoxes ? k : k - kNumBoxes);
    if (!InsideField(d, rects[k], 0)) return name + " is outside the field";
    for (int j = k + 1; j < int(rects.size()); ++j)
      if (Present(rects[j]) && ObbsOverlap(rects[k], rects[j], 0))
        return name + " overlaps another body";
  }
  const float r = float(d.robot_diameter) / 2;
  for (int i = 0; i < kNumRobots; ++i) {
    if (auto e = CheckDisc(d, l, l.starts[i], r, 0, "start", i); !e.empty()) return e;
    for (int j = i + 1; j < kNumRobots; ++j)
      if (Distance(l.starts[i], l.starts[j]) < 2 * r) return "starts overlap";
  }
  for (int i = 0; i < kNumTargets; ++i)
    if (auto e = CheckDisc(d, l, l.targets[i], r, 1, "target", i); !e.empty()) return e;
  return "";
}
}  // namespace

std::string CheckLayout(const ArenaDef& d, const Layout& l) {
  if (auto e = CheckGeometry(d, l); !e.empty()) return e;
  const float r = float(d.robot_diameter) / 2;
  const FreeSpaceGrid grid(d, l, kCheckCell, r);
  // One flood fill from start 0: every other start and every target must be in its region.
  const std::vector<uint8_t> region = grid.Reachable(l.starts[0]);
  for (int i = 1; i < kNumRobots; ++i)
    if (!grid.InRegion(region, l.starts[i]))
      return "start " + std::to_string(i) + " is cut off from start 0";
  for (int j = 0; j < kNumTargets; ++j)
    if (!grid.InRegion(region, l.targets[j]))
      return "target " + std::to_string(j) + " is unreachable from the starts";
  return "";
}

namespace {

// The family of one layout, drawn in proportion to the arena's weights. With the gate alone
// weighted (the paper's world) nothing is drawn, so those layouts and their seeds are unchanged.
ObstacleFamily DrawFamily(const ArenaDef& d, Rng& rng) {
  if (d.family_wall <= 0 && d.family_blocks <= 0 && d.family_none <= 0)
    return ObstacleFamily::kGate;
  const double w[4] = {d.family_gate, d.family_wall, d.family_blocks, d.family_none};
  double u = rng.Uniform() * (w[0] + w[1] + w[2] + w[3]);
  for (int k = 0; k < 3; ++k) {
    if (u < w[k]) return ObstacleFamily(k);
    u -= w[k];
  }
  return ObstacleFamily::kNone;
}

bool ClearOfBoxes(const Layout& l, const Obb& o, float clear) {
  for (const Obb& box : l.boxes)
    if (ObbsOverlap(o, box, clear)) return false;
  return true;
}

// The paper's gate: two obstacles on one axis with obstacle_gap of clear space between them.
bool PlaceGate(const ArenaDef& d, Rng& rng, Layout& l) {
  const float clear = float(d.layout_clearance);
  // The field's sides as floats, as the generator has always drawn them (the same layouts).
  const float W = float(d.field_width), H = float(d.field_height);
  const Vec2 gate = {float(rng.Uniform(0, W)), float(rng.Uniform(0, H))};
  const float gate_angle = float(rng.Uniform(0, kPi));
  const Vec2 axis = Rotate({1, 0}, gate_angle);
  const float reach = float(d.obstacle_gap + d.obstacle_length) / 2;
  bool ok = true;
  for (int o = 0; o < 2; ++o) {
    l.obstacles[o].center = gate + (o == 0 ? -reach : reach) * axis;
    l.obstacles[o].half = {float(d.obstacle_length) / 2, float(d.obstacle_width) / 2};
    l.obstacles[o].angle = gate_angle;
    ok = ok && InsideField(d, l.obstacles[o], clear) && ClearOfBoxes(l, l.obstacles[o], clear);
  }
  return ok;
}

// A wall across the field between the two boxes, in two pieces either side of one door. Each
// piece runs from the door to within divider_end_gap of the field's edge (its nearest corner:
// a slanted end is shortened until both corners are inside), so the door is the way through.
bool PlaceWall(const ArenaDef& d, Rng& rng, Layout& l) {
  const float clear = float(d.layout_clearance);
  const float W = float(d.field_width), H = float(d.field_height);
  const Vec2 a = l.boxes[0].center, b = l.boxes[1].center;
  const Vec2 ab = b - a;
  const float len = Length(ab);
  if (len <= 0) return false;
  const Vec2 n = (1.0f / len) * ab;
  const float tilt = float(rng.Uniform(-d.divider_tilt_deg, d.divider_tilt_deg)) * kPi / 180;
  const Vec2 u = Rotate({-n.y, n.x}, tilt);  // along the wall
  const Vec2 cross = a + float(rng.Uniform(0.35, 0.65)) * ab;
  const Vec2 door = cross + float(rng.Uniform(-d.door_offset, d.door_offset)) * u;
  const float door_width = float(rng.Uniform(d.door_width_min, d.door_width_max));
  const float gap = float(rng.Uniform(0, d.divider_end_gap));
  const float half_t = float(d.divider_thickness) / 2;
  if (door.x < 0 || door.y < 0 || door.x > W || door.y > H) return false;
  // The doorway itself stays clear of the boxes: a box standing in it would be a second wall.
  const Obb doorway{door, {door_width / 2, half_t}, std::atan2(u.y, u.x)};
  if (!ClearOfBoxes(l, doorway, clear)) return false;
  for (int side = 0; side < 2; ++side) {
    const Vec2 dir = side == 0 ? u : -1.0f * u;
    const Vec2 from = door + (door_width / 2) * dir;
    if (from.x < 0 || from.y < 0 || from.x > W || from.y > H) return false;
    Obb& piece = l.obstacles[size_t(side)];
    piece.angle = std::atan2(dir.y, dir.x);
    for (float length = RayFieldWalls(from, dir, W, H) - gap;; length -= 0.005f) {
      if (length < 0.1f) return false;  // the door is at the field's edge: not one door
      piece.center = from + (length / 2) * dir;
      piece.half = {length / 2, half_t};
      // Inside with `gap` to spare at its nearest corner.
      if (InsideField(d, piece, gap)) break;
    }
    if (!ClearOfBoxes(l, piece, clear)) return false;
  }
  return true;
}

// blocks_min..blocks_max rectangles, each clear of the boxes, the walls and one another.
bool PlaceBlocks(const ArenaDef& d, Rng& rng, Layout& l) {
  const float clear = float(d.layout_clearance);
  const int count = d.blocks_min + int(rng.Below(uint32_t(d.blocks_max - d.blocks_min + 1)));
  for (int k = 0; k < count; ++k) {
    bool placed = false;
    for (int tries = 0; tries < 50 && !placed; ++tries) {
      Obb block;
      const float length = float(rng.Uniform(d.block_length_min, d.block_length_max));
      const float width = float(rng.Uniform(d.block_width_min, d.block_width_max));
      block.half = {length / 2, std::min(width, length) / 2};
      block.angle = float(rng.Uniform(0, kPi));
      block.center = {float(rng.Uniform(0, float(d.field_width))),
                      float(rng.Uniform(0, float(d.field_height)))};
      placed = InsideField(d, block, clear) && ClearOfBoxes(l, block, clear);
      for (int j = 0; j < k && placed; ++j)
        placed = !ObbsOverlap(block, l.obstacles[size_t(j)], clear);
      if (placed) l.obstacles[size_t(k)] = block;
    }
    if (!placed) return false;
  }
  return true;
}

}  // namespace

Layout GenerateLayout(const ArenaDef& d, uint64_t seed) {
  Rng rng(seed);
  const float clear = float(d.layout_clearance);
  const float W = float(d.field_width), H = float(d.field_height);
  // Rejection sampling. The paper's world needs a few tries; a narrow world (boxes at the field's
  // far corners: 2.8-3.6 m apart) needs thousands, so the cap is far above either. A layout the
  // paper's world found below the old cap of 5,000 is found at the same attempt, the same layout.
  constexpr int kMaxAttempts = 200000;
  for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
    Layout l;
    bool ok = true;
    for (int b = 0; b < kNumBoxes && ok; ++b) {
      l.box_size[b] = int(rng.Below(3));
      Vec2 size = BoxSize(d, l.box_size[b]);
      if (d.box_size_jitter > 0) {
        size.x *= float(rng.Uniform(1 - d.box_size_jitter, 1 + d.box_size_jitter));
        size.y *= float(rng.Uniform(1 - d.box_size_jitter, 1 + d.box_size_jitter));
      }
      l.boxes[b].half = 0.5f * size;
      l.boxes[b].angle = float(rng.Uniform(0, kPi));
      l.boxes[b].center = {float(rng.Uniform(0, W)), float(rng.Uniform(0, H))};
      ok = InsideField(d, l.boxes[b], clear);
    }
    if (!ok) continue;
    const float centre_gap = Distance(l.boxes[0].center, l.boxes[1].center);
    if (centre_gap < d.min_box_distance || centre_gap > d.max_box_distance) continue;
    if (ObbsOverlap(l.boxes[0], l.boxes[1], clear)) continue;
    l.family = DrawFamily(d, rng);
    switch (l.family) {
      case ObstacleFamily::kGate:
        ok = PlaceGate(d, rng, l);
        break;
      case ObstacleFamily::kWall:
        ok = PlaceWall(d, rng, l);
        break;
      case ObstacleFamily::kBlocks:
        ok = PlaceBlocks(d, rng, l);
        break;
      default:
        break;
    }
    if (!ok) continue;
    const auto start_grasp = GraspPoints(d, l.boxes[0]);
    for (int i = 0; i < kNumRobots; ++i) {
      const float rad = float(d.start_noise * std::sqrt(rng.Uniform()));
      const float th = float(rng.Uniform(0, 2 * kPi));
      l.starts[i] = start_grasp[i] + Rotate({rad, 0}, th);
    }
    l.targets = GraspPoints(d, l.boxes[1]);
    // When every pair of static bodies (and each body and the walls) is further apart than a
    // robot is wide, the free space is connected: the grown bodies are disjoint convex holes in
    // the shrunk field. Then the grid search of CheckLayout cannot fail and is skipped here;
    // the layout test runs the full CheckLayout on 10,000 layouts to back this up. A wall
    // family's pieces reach the field's edge on purpose, so those layouts always get the search.
    const bool connected_by_construction =
        d.layout_clearance > d.robot_diameter && l.family != ObstacleFamily::kWall;
    if ((connected_by_construction ? CheckGeometry(d, l) : CheckLayout(d, l)).empty()) return l;
  }
  throw std::runtime_error("no valid layout found in " + std::to_string(kMaxAttempts) +
                           " attempts for seed " + std::to_string(seed) +
                           "; the arena config is too tight");
}

// ---------------------------------------------------------------------------------------------

FreeSpaceGrid::FreeSpaceGrid(const ArenaDef& d, const Layout& l, float cell, float inflate)
    : nx_(std::max(1, int(std::ceil(d.field_width / cell)))),
      ny_(std::max(1, int(std::ceil(d.field_height / cell)))),
      cell_(cell),
      free_(size_t(nx_) * ny_, 0) {
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix)
      free_[size_t(iy) * nx_ + ix] = WallDistance(d, CenterOf(ix, iy)) >= inflate;
  // Block the cells within `inflate` of each rect, visiting only the rect's grown bounding box.
  for (const Obb& r : StaticRects(l)) {
    if (!Present(r)) continue;
    const float c = std::fabs(std::cos(r.angle)), s = std::fabs(std::sin(r.angle));
    const float ex = c * r.half.x + s * r.half.y + inflate,
                ey = s * r.half.x + c * r.half.y + inflate;
    int x0, y0, x1, y1;
    CellOf({r.center.x - ex, r.center.y - ey}, &x0, &y0);
    CellOf({r.center.x + ex, r.center.y + ey}, &x1, &y1);
    for (int iy = y0; iy <= y1; ++iy)
      for (int ix = x0; ix <= x1; ++ix)
        if (PointObbDistance(CenterOf(ix, iy), r) < inflate) free_[size_t(iy) * nx_ + ix] = 0;
  }
}

void FreeSpaceGrid::CellOf(Vec2 p, int* ix, int* iy) const {
  *ix = std::clamp(int(p.x / cell_), 0, nx_ - 1);
  *iy = std::clamp(int(p.y / cell_), 0, ny_ - 1);
}

bool FreeSpaceGrid::NearestFree(Vec2 p, int* ix, int* iy) const {
  int cx, cy;
  CellOf(p, &cx, &cy);
  float best = std::numeric_limits<float>::infinity();
  for (int dy = -3; dy <= 3; ++dy)
    for (int dx = -3; dx <= 3; ++dx) {
      const int x = cx + dx, y = cy + dy;
      if (x < 0 || y < 0 || x >= nx_ || y >= ny_ || !Free(x, y)) continue;
      const float dist = Distance(CenterOf(x, y), p);
      if (dist < best) best = dist, *ix = x, *iy = y;
    }
  return best < std::numeric_limits<float>::infinity();
}

std::vector<uint8_t> FreeSpaceGrid::Reachable(Vec2 from) const {
  std::vector<uint8_t> seen(free_.size(), 0);
  int ax, ay;
  if (!NearestFree(from, &ax, &ay)) return seen;
  std::vector<int> stack = {ay * nx_ + ax};
  seen[stack[0]] = 1;
  while (!stack.empty()) {
    const int c = stack.back();
    stack.pop_back();
    const int x = c % nx_, y = c / nx_;
    const int nbr[4][2] = {{x + 1, y}, {x - 1, y}, {x, y + 1}, {x, y - 1}};
    for (const auto& n : nbr) {
      if (n[0] < 0 || n[1] < 0 || n[0] >= nx_ || n[1] >= ny_) continue;
      const int k = n[1] * nx_ + n[0];
      if (!seen[k] && free_[k]) seen[k] = 1, stack.push_back(k);
    }
  }
  return seen;
}

bool FreeSpaceGrid::InRegion(const std::vector<uint8_t>& region, Vec2 p) const {
  int x, y;
  return NearestFree(p, &x, &y) && region[size_t(y) * nx_ + x];
}

bool FreeSpaceGrid::Connected(Vec2 a, Vec2 b) const { return InRegion(Reachable(a), b); }

std::vector<float> FreeSpaceGrid::DistanceField(Vec2 goal) const {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::vector<float> dist(free_.size(), kInf);
  int gx, gy;
  if (!NearestFree(goal, &gx, &gy)) return dist;
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  const int g = gy * nx_ + gx;
  dist[g] = Distance(CenterOf(gx, gy), goal);
  queue.push({dist[g], g});
  const float diag = cell_ * std::numbers::sqrt2_v<float>;
  while (!queue.empty()) {
    const auto [du, u] = queue.top();
    queue.pop();
    if (du > dist[u]) continue;
    const int x = u % nx_, y = u / nx_;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const int vx = x + dx, vy = y + dy;
        if (vx < 0 || vy < 0 || vx >= nx_ || vy >= ny_) continue;
        const int v = vy * nx_ + vx;
        if (!free_[v]) continue;
        // No corner cutting past a blocked cell.
        if (dx != 0 && dy != 0 && (!free_[y * nx_ + vx] || !free_[vy * nx_ + x])) continue;
        const float nd = du + ((dx != 0 && dy != 0) ? diag : cell_);
        if (nd < dist[v]) dist[v] = nd, queue.push({nd, v});
      }
  }
  return dist;
}

}  // namespace ddq
