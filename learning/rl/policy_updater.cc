#include "learning/rl/policy_updater.h"

#include <cmath>

namespace evb::rl {

Vector Standardize(const Vector& v) {
  if (v.size() == 0) return v;
  const double mean = v.mean();
  const double sd = std::sqrt((v.array() - mean).square().mean());
  return (v.array() - mean) / (sd + 1e-8);
}

}  // namespace evb::rl
