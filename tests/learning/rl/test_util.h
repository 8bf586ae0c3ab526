#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>

#include "core/base/types.h"

namespace evb::rl::testing {

/// Central-difference step: truncation ~ h^2 f''' / 6 and rounding ~ eps |f| / h balance near
/// 1e-10 per unit scale at h = 1e-5.
constexpr double kFdStep = 1e-5;

/// Tolerance for a central difference of a function of magnitude `scale`: a factor of 1000 over
/// h^2 + eps / h for the third derivative and the rounding of the batched sums.
inline double FdTolerance(double scale) {
  const double eps = std::numeric_limits<double>::epsilon();
  return 1000.0 * (kFdStep * kFdStep + eps / kFdStep) * std::max(1.0, scale);
}

/// Gaussian rows from a seeded local generator.
inline RowMatrix RandomRows(Eigen::Index n, Eigen::Index d, uint64_t seed, double sd = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sd);
  RowMatrix x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  return x;
}

inline Vector RandomVector(Eigen::Index n, uint64_t seed, double sd = 1.0) {
  return RandomRows(n, 1, seed, sd).col(0);
}

/// Central-difference gradient of f at x.
inline Vector NumericGradient(const std::function<double(const Vector&)>& f, const Vector& x) {
  Vector g(x.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    Vector up = x, down = x;
    up[k] += kFdStep;
    down[k] -= kFdStep;
    g[k] = (f(up) - f(down)) / (2 * kFdStep);
  }
  return g;
}

}  // namespace evb::rl::testing
