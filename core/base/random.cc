#include "core/base/random.h"

#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

#include "core/base/check.h"

namespace evb {

double StandardNormal(Rng& rng) {
  const double u1 = 1.0 - Uniform01(rng);
  const double u2 = Uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

uint64_t UniformBelow(Rng& rng, uint64_t n) {
  EVB_DEMAND(n > 0);
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t r = rng();
  while (r >= limit) r = rng();
  return r % n;
}

int64_t UniformInt(Rng& rng, int64_t low, int64_t high) {
  EVB_DEMAND(low <= high);
  const uint64_t span = static_cast<uint64_t>(high) - static_cast<uint64_t>(low);
  const uint64_t offset = span == UINT64_MAX ? rng() : UniformBelow(rng, span + 1);
  return static_cast<int64_t>(static_cast<uint64_t>(low) + offset);
}

std::vector<int64_t> RandomPermutation(int64_t n, Rng& rng) {
  std::vector<int64_t> order(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  // fisher-yates from the back
  for (int64_t i = n - 1; i > 0; --i) {
    const auto j = static_cast<int64_t>(UniformBelow(rng, static_cast<uint64_t>(i + 1)));
    std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(j)]);
  }
  return order;
}

std::string RngState(const Rng& rng) {
  std::ostringstream out;
  out << rng;
  return out.str();
}

Rng RngFromState(const std::string& state) {
  std::istringstream in(state);
  Rng rng;
  in >> rng;
  if (in.fail()) throw FormatError("corrupt: the random generator state does not parse");
  return rng;
}

}  // namespace evb
