#pragma once

#include "core/base/types.h"

namespace evb {

/// r = exp(-tau * Omega^power): r in (0, 1], close to 1 on the expert's support.
struct RewardTransform {
  double tau = 1.0;
  double power = 1.0;

  double Apply(double omega) const;
  Vector Apply(const Vector& omega) const;
};

/// The calibration rule (method.md "tau"): the tau for which the q-quantile of held-out expert
/// Omega gets reward r_star. Throws InputError when that quantile is 0 (no tau can do it).
double CalibrateTau(const Vector& held_out_omega, double q, double r_star, double power);

}  // namespace evb
