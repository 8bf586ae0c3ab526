#pragma once

// Seeded standard-normal float32 matrices for the kernels' tests.
#include <random>

#include "core/base/types.h"

namespace evb::testing_support {

/// rows x cols entries drawn from N(0, 1) by a generator seeded with seed (row-major).
inline RowMatrixF RandomNormalF(Eigen::Index rows, Eigen::Index cols, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  RowMatrixF m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
  return m;
}

}  // namespace evb::testing_support
