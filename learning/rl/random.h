#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/base/types.h"

namespace evb::rl {

/// The generator behind every random choice of the learners (sampling, shuffling, episode
/// seeds). std::mt19937_64's sequence is fixed by the standard; the conversions below avoid the
/// library-specific std:: distributions so that a seed gives the same run on every platform.
using Rng = std::mt19937_64;

/// Uniform in [0, 1) from the top 53 bits.
inline double Uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Standard normal by Box-Muller (one draw per call; u1 in (0, 1] keeps the log finite).
inline double StandardNormal(Rng& rng) {
  const double u1 = 1.0 - Uniform01(rng);
  const double u2 = Uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

/// A uniformly random permutation of 0..n-1 (Fisher-Yates, unbiased).
std::vector<Eigen::Index> RandomPermutation(Eigen::Index n, Rng& rng);

/// The generator's full state as text (the standard's stream format) and back, for checkpoints.
/// RngFromState throws FormatError on text that is not a generator state.
std::string RngState(const Rng& rng);
Rng RngFromState(const std::string& state);

}  // namespace evb::rl
