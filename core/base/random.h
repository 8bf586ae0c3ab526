#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace evb {

/// The one random source of the project. std::mt19937_64's sequence is fixed by the standard;
/// the conversions below are written out because std::uniform_real_distribution,
/// std::normal_distribution and std::uniform_int_distribution are implementation-defined (their
/// output differs between standard libraries), so a seed gives the same draws on every platform.
/// Nothing in the project draws through a std:: distribution (tests/core/base/random_test.cc
/// pins the sequences; tests/layout/check_layout.py refuses a std:: distribution in the sources).
using Rng = std::mt19937_64;

/// Uniform on [0, 1) from the top 53 bits of one draw.
inline double Uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Uniform on [low, high).
inline double Uniform(Rng& rng, double low, double high) { return low + (high - low) * Uniform01(rng); }

/// Standard normal by Box-Muller: two draws per value, the second variate discarded (so a value
/// depends on its own two draws only); u1 in (0, 1] keeps the log finite.
double StandardNormal(Rng& rng);

/// Uniform integer in [0, n) by rejection of the biased top range (n > 0).
uint64_t UniformBelow(Rng& rng, uint64_t n);

/// Uniform integer in [low, high] (low <= high).
int64_t UniformInt(Rng& rng, int64_t low, int64_t high);

/// A uniformly random permutation of 0..n-1 (Fisher-Yates from the back, unbiased).
std::vector<int64_t> RandomPermutation(int64_t n, Rng& rng);

/// The generator's full state as text (the standard's stream format) and back, for checkpoints.
/// RngFromState throws FormatError on text that is not a generator state.
std::string RngState(const Rng& rng);
Rng RngFromState(const std::string& state);

}  // namespace evb
