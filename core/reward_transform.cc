#include "core/reward_transform.h"

#include <cmath>

#include "core/base/check.h"
#include "core/metrics.h"

namespace evb {

double RewardTransform::Apply(double omega) const {
  return std::exp(-tau * (power == 1.0 ? omega : std::pow(omega, power)));
}

Vector RewardTransform::Apply(const Vector& omega) const {
  // element by element through the scalar form: Eigen's vectorised exp differs from std::exp in
  // the last bits and only covers whole packets, so a row's reward would depend on its position
  Vector reward(omega.size());
  for (Eigen::Index i = 0; i < omega.size(); ++i) reward[i] = Apply(omega[i]);
  return reward;
}

double CalibrateTau(const Vector& held_out_omega, double q, double r_star, double power) {
  EVB_THROW_UNLESS(q > 0 && q < 1, "calibration quantile must be in (0, 1), got " << q);
  EVB_THROW_UNLESS(r_star > 0 && r_star < 1, "calibration reward must be in (0, 1), got " << r_star);
  // exp(-tau * Omega_q^power) = r_star
  const double omega_q = Quantile(held_out_omega, q);
  const double denom = std::pow(omega_q, power);
  EVB_THROW_UNLESS(denom > 0 && std::isfinite(denom),
                   "cannot calibrate tau: the " << q << "-quantile of held-out Omega is " << omega_q
                                                << "; give --tau instead");
  return -std::log(r_star) / denom;
}

}  // namespace evb
