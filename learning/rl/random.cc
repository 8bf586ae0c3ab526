#include "learning/rl/random.h"

#include <sstream>
#include <utility>

#include "core/base/check.h"

namespace evb::rl {

namespace {

// uniform integer in [0, n) by rejection of the biased top range
uint64_t UniformBelow(Rng& rng, uint64_t n) {
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t r = rng();
  while (r >= limit) r = rng();
  return r % n;
}

}  // namespace

std::vector<Eigen::Index> RandomPermutation(Eigen::Index n, Rng& rng) {
  std::vector<Eigen::Index> order(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  // fisher-yates from the back
  for (Eigen::Index i = n - 1; i > 0; --i) {
    const auto j = static_cast<Eigen::Index>(UniformBelow(rng, static_cast<uint64_t>(i + 1)));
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

}  // namespace evb::rl
