#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace evb::sim {

/// Reset noise draws. std::mt19937_64 is fully specified by the standard; the conversions below
/// are written out (not std::uniform_real_distribution / std::normal_distribution, whose
/// algorithms are implementation-defined), so a seed gives the same noise on every platform.

/// Uniform on [0, 1) from the top 53 bits of one draw.
inline double Uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Uniform on [low, high).
inline double Uniform(std::mt19937_64& rng, double low, double high) {
  return low + (high - low) * Uniform01(rng);
}

/// Standard normal by Box-Muller (two draws per value; the second variate is discarded).
inline double StandardNormal(std::mt19937_64& rng) {
  const double u1 = 1.0 - Uniform01(rng);  // (0, 1]: log stays finite
  const double u2 = Uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace evb::sim
