// Single-core float GEMM throughput, the yardstick the learner's updates/s are judged against.
#pragma once

namespace ddq {

// Multiplies two n x n float matrices with Eigen, single-threaded, repeatedly for about
// `seconds` of wall time (at least once, after one untimed warm-up), and returns GFLOP/s
// counting 2 n^3 flops per product. Calls Eigen::setNbThreads(1) (a no-op without OpenMP).
// Throws std::invalid_argument unless n > 0 and seconds >= 0.
double MeasureGemmGflops(int n = 256, double seconds = 0.5);

}  // namespace ddq
