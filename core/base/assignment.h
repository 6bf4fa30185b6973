// Least-cost assignment of robots to targets (docs/ARENA.md): targets are not assigned in advance,
// so the distance term uses the permutation with the least total distance, recomputed every step.
#pragma once

#include <array>
#include <limits>

#include "core/base/geometry.h"
#include "core/config/arena_def.h"

namespace ddq {

static_assert(kNumRobots == 3 && kNumTargets == 3, "the assignment enumerates 3! permutations");
inline constexpr int kPermutations[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                            {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};

struct Assignment {
  std::array<int, kNumRobots> target{};  // target index of robot i
  std::array<float, kNumRobots> distance{};
  float total = 0;
};

// `cost(i, j)` is the cost of robot i taking target j. Ties go to the first permutation in
// kPermutations order, so the result is deterministic.
template <class Cost>
Assignment LeastCostAssignment(Cost&& cost) {
  Assignment best;
  best.total = std::numeric_limits<float>::infinity();
  for (const auto& perm : kPermutations) {
    std::array<float, kNumRobots> d;
    float total = 0;
    for (int i = 0; i < kNumRobots; ++i) total += d[i] = cost(i, perm[i]);
    if (total < best.total) {
      best.total = total;
      best.distance = d;
      for (int i = 0; i < kNumRobots; ++i) best.target[i] = perm[i];
    }
  }
  return best;
}

inline Assignment EuclideanAssignment(const std::array<Vec2, kNumRobots>& robots,
                                      const std::array<Vec2, kNumTargets>& targets) {
  return LeastCostAssignment([&](int i, int j) { return Distance(robots[i], targets[j]); });
}

}  // namespace ddq
