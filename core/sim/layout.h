// Random formation-change layouts (docs/ARENA.md): two transport boxes, 0 to kMaxObstacles static
// obstacles from one of the world's families (the paper's 0.90 m gate by default; a wall with a
// door, scattered blocks, none), starts at the grasp points of box 1 and targets at the grasp
// points of box 2.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/base/geometry.h"
#include "core/config/arena_def.h"

namespace ddq {

// Where a layout's obstacles came from.
enum class ObstacleFamily : uint8_t { kGate = 0, kWall = 1, kBlocks = 2, kNone = 3, kFile = 4 };
const char* Name(ObstacleFamily f);

struct Layout {
  std::array<Obb, kNumBoxes> boxes;            // [0] robots start here, [1] targets are here
  std::array<int, kNumBoxes> box_size{};       // 0 small, 1 medium, 2 big (-1: not a size class)
  std::array<Obb, kMaxObstacles> obstacles{};  // present ones (Present) first, the rest zero
  ObstacleFamily family = ObstacleFamily::kGate;
  std::array<Vec2, kNumRobots> starts;
  std::array<Vec2, kNumTargets> targets;
};

// The three grasp points around a box: one centred on a long side, two on the other.
std::array<Vec2, 3> GraspPoints(const ArenaDef& def, const Obb& box);

// Draws a valid layout; the result is a pure function of (def, seed). Throws std::runtime_error
// if no valid layout is found (only possible for an infeasible config).
Layout GenerateLayout(const ArenaDef& def, uint64_t seed);

// Empty when the layout is valid, else the first reason it is not: a body outside the field,
// overlapping bodies, a start or target disc inside a body, or a target unreachable from a
// start through the free space.
std::string CheckLayout(const ArenaDef& def, const Layout& layout);

// The number of present obstacles.
int ObstacleCount(const Layout& layout);

// Every static rectangle slot of a layout (boxes, then the kMaxObstacles obstacle slots, absent
// ones zero).
std::array<Obb, kNumBoxes + kMaxObstacles> StaticRects(const Layout& layout);

// A grid over the field marking where a robot centre (grown by `inflate`) is free.
class FreeSpaceGrid {
 public:
  FreeSpaceGrid(const ArenaDef& def, const Layout& layout, float cell, float inflate);
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  float cell() const { return cell_; }
  bool Free(int ix, int iy) const { return free_[iy * nx_ + ix] != 0; }
  // Cell of a point, clamped into the grid.
  void CellOf(Vec2 p, int* ix, int* iy) const;
  Vec2 CenterOf(int ix, int iy) const { return {(ix + 0.5f) * cell_, (iy + 0.5f) * cell_}; }
  // True if the free cells of `a` and `b` (or their nearest free cells) are connected.
  bool Connected(Vec2 a, Vec2 b) const;
  // Cells reachable from a point's nearest free cell (4-connected flood fill), as 0/1 flags.
  std::vector<uint8_t> Reachable(Vec2 from) const;
  // True if the nearest free cell to p lies in `region` (from Reachable).
  bool InRegion(const std::vector<uint8_t>& region, Vec2 p) const;
  // Geodesic distance (metres) from every cell to `goal` through free cells, 8-connected;
  // +inf where unreachable.
  std::vector<float> DistanceField(Vec2 goal) const;
  // Nearest free cell to a point (the point's own cell if free); false if none within 3 cells.
  bool NearestFree(Vec2 p, int* ix, int* iy) const;

 private:
  int nx_, ny_;
  float cell_;
  std::vector<uint8_t> free_;
};

}  // namespace ddq
