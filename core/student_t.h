#pragma once

namespace evb {

/// Regularised incomplete beta function I_x(a, b), a, b > 0, x in [0, 1].
double RegularizedIncompleteBeta(double a, double b, double x);
/// CDF of Student's t with df degrees of freedom.
double StudentTCdf(double t, double df);
/// Quantile: the t with StudentTCdf(t, df) = p, p in (0, 1). Accurate to about 1e-12.
double StudentTQuantile(double p, double df);

}  // namespace evb
