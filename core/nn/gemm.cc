#include "core/nn/gemm.h"

#include <chrono>
#include <stdexcept>

#include "core/nn/nn.h"  // Eigen, behind the GCC 12 AVX-512 warning workaround

namespace ddq {

double MeasureGemmGflops(int n, double seconds) {
  if (n <= 0) throw std::invalid_argument("MeasureGemmGflops: n must be > 0");
  if (!(seconds >= 0)) throw std::invalid_argument("MeasureGemmGflops: seconds must be >= 0");
  Eigen::setNbThreads(1);
  // Deterministic, well-scaled operands (no denormals, nothing the compiler can fold).
  Eigen::MatrixXf a(n, n), b(n, n), c(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      a(i, j) = float((i * 7 + j * 3) % 17) / 17 - 0.5f;
      b(i, j) = float((i * 5 + j * 11) % 13) / 13 - 0.5f;
    }
  }
  c.noalias() = a * b;  // warm-up: caches, page faults, frequency ramp
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto budget = std::chrono::duration<double>(seconds);
  long products = 0;
  double elapsed = 0;
  do {
    c.noalias() = a * b;
    // Feed the result back so successive products depend on each other and none is elided;
    // the scale keeps the values bounded.
    a(0, 0) = c(n - 1, n - 1) * 1e-3f;
    ++products;
    elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  } while (elapsed < budget.count());
  return 2.0 * double(n) * n * n * double(products) / elapsed * 1e-9;
}

}  // namespace ddq
