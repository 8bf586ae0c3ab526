#pragma once

namespace evb::kernels {

/// 2^f for f in [-1/2, 1/2] in float32, relative error below 3e-7 (tests/core/kernels/
/// gaussian_sums_test.cc): a degree-5 polynomial fitted for relative error on that interval
/// (Lawson-reweighted least squares at Chebyshev nodes; 7.5e-8 with exact coefficients, 1.5e-7
/// with these float ones). F is float or a GCC vector of floats, so the kernels that split
/// 2^E = 2^round(E) 2^f (gaussian_sums.cc) evaluate it a vector at a time.
template <typename F>
inline F Exp2Reduced(F f) {
  F p = f * 0.001327647129073739f + 0.009675540961325169f;
  p = p * f + 0.05550713092088699f;
  p = p * f + 0.24022120237350464f;
  p = p * f + 0.6931469440460205f;
  return p * f + 1.0000001192092896f;
}

}  // namespace evb::kernels
