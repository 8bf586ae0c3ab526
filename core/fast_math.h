#pragma once

// Branch-free exp and cos for doubles that the compiler vectorises inside plain loops (Eigen 3.4
// has no vectorised double cos, and std::exp / std::cos are scalar calls), and their float32
// forms. Accuracy: FastExp has a relative error below 1e-14 on [kFastExpMin, 0] (float32: 3e-7 on
// [kFastExpMinFloat, 0]); FastCos an absolute error below 1e-15 for |x| <= kFastCosMaxArg
// (float32: 2e-7; tests/core/fast_math_test.cc measures each). Loops that use them should be
// compiled with -fno-trapping-math, so that GCC if-converts the selections into vector blends.
//
// Why not SLEEF (Debian libsleef-dev 3.5): measured against its AVX2 functions by
// bench/vector_math_bench.cc (one thread, 16384 values in L2, grid stopped, 2026-12-22; the JSON
// is results/bench/vector_math.json), these are faster at the accuracy the kernels need: FastCos
// 1.07e9 values/s against SLEEF's 3.5-ULP cos at 5.6e8 (1.9x) in double and 2.98e9 against 2.5e9
// (1.2x) in float; FastExp 1.54e9 against SLEEF's 1-ULP exp at 9.4e8 (1.6x). Every variant's error
// is within what the kernels need (the bench checks it before timing). SLEEF's functions are calls
// through its dispatcher; these inline into the kernels' loops.
#include <bit>
#include <cstddef>
#include <cstdint>
#include <numbers>

namespace evb {

/// c[0] + r (c[1] + r (c[2] + ...)): the polynomial with coefficients c, lowest degree first, by
/// Horner's rule (the loop is unrolled: N is known).
template <typename T, size_t N>
inline T Horner(T r, const T (&c)[N]) {
  T p = c[N - 1];
  for (size_t i = N - 1; i-- > 0;) p = p * r + c[i];
  return p;
}

/// Smallest argument of FastExp (exp(-700) ~ 1e-304 is still a normal double).
inline constexpr double kFastExpMin = -700.0;

/// e^x for x in [kFastExpMin, 0]: x = n ln 2 + r with |r| <= ln 2 / 2 (Cody-Waite with a two-part
/// ln 2), e^r by its degree-11 Taylor polynomial (remainder < 2e-16), 2^n added to the exponent bits.
inline double FastExp(double x) {
  constexpr double kShifter = 0x1.8p52;  // x log2(e) + kShifter rounds to an integer in the low bits
  const double t = x * std::numbers::log2e + kShifter;
  const double n = t - kShifter;
  const double r = (x - n * 0x1.62e42fefa39efp-1) - n * 0x1.abc9e3b39803fp-56;
  constexpr double kTaylor[] = {1.0,         1.0,          0.5,           1.0 / 6.0,      1.0 / 24.0,
                                 1.0 / 120.0, 1.0 / 720.0,  1.0 / 5040.0,  1.0 / 40320.0,  1.0 / 362880.0,
                                 1.0 / 3628800.0, 1.0 / 39916800.0};
  const double p = Horner(r, kTaylor);
  // n >= -1010 here, so 2^n p stays normal
  return std::bit_cast<double>(std::bit_cast<int64_t>(p) + (std::bit_cast<int64_t>(t) << 52));
}

/// Smallest argument of the float32 FastExp (e^-87 ~ 1.6e-38 is still a normal float).
inline constexpr float kFastExpMinFloat = -87.0f;

/// e^x in float32 for x in [kFastExpMinFloat, 0], relative error below 3e-7 (tests/core/
/// fast_math_test.cc): the same scheme in single precision, x = n ln 2 + r with Cephes's two-part
/// ln 2 (its first part has 9 significant bits, so n times it is exact for |n| < 2^15), e^r by
/// its degree-7 Taylor polynomial (remainder < 6e-9 on |r| <= ln 2 / 2), 2^n added to the exponent
/// bits (n >= -126 and then r > 0.33, so the result stays normal).
inline float FastExp(float x) {
  constexpr float kShifter = 0x1.8p23f;
  const float t = x * std::numbers::log2e_v<float> + kShifter;
  const float n = t - kShifter;
  const float r = (x - n * 0.693359375f) - n * -2.12194440e-4f;
  constexpr float kTaylor[] = {1.0f, 1.0f, 0.5f, 1.0f / 6.0f, 1.0f / 24.0f, 1.0f / 120.0f, 1.0f / 720.0f, 1.0f / 5040.0f};
  const float p = Horner(r, kTaylor);
  return std::bit_cast<float>(std::bit_cast<uint32_t>(p) + (std::bit_cast<uint32_t>(t) << 23));
}

/// Largest |x| for which FastCos keeps its accuracy (callers fall back to std::cos beyond it).
inline constexpr double kFastCosMaxArg = 1e5;

/// cos(x) for |x| <= kFastCosMaxArg: x = q pi/2 + r with |r| <= pi/4 (Cody-Waite with a three-part
/// pi/2, exact products for |q| < 2^20), then the minimax polynomials of fdlibm's __kernel_sin and
/// __kernel_cos on r, chosen and signed by q mod 4.
inline double FastCos(double x) {
  constexpr double kShifter = 0x1.8p52;
  const double t = x * (2.0 / std::numbers::pi) + kShifter;
  const double q = t - kShifter;
  const int64_t quadrant = std::bit_cast<int64_t>(t);  // low bits: q mod 4 (the offset 2^51 is 0 mod 4)
  const double r = ((x - q * 1.57079632673412561417e+00) - q * 6.07710050630396597660e-11) -
                   q * 2.02226624871116645580e-21;
  const double z = r * r;
  const double sin_r =
      r + r * z *
              (-1.66666666666666324348e-01 +
               z * (8.33333333332248946124e-03 +
                    z * (-1.98412698298579493134e-04 +
                         z * (2.75573137070700676789e-06 +
                              z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const double cos_r =
      1.0 - 0.5 * z +
      z * z *
          (4.16666666666666019037e-02 +
           z * (-1.38888888888741095749e-03 +
                z * (2.48015872894767294178e-05 +
                     z * (-2.75573143513906633035e-07 +
                          z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  // cos(q pi/2 + r) = cos r, -sin r, -cos r, sin r for q = 0, 1, 2, 3 (mod 4)
  const double v = (quadrant & 1) ? sin_r : cos_r;
  const int64_t flip = ((quadrant + 1) & 2) << 62;  // negative for q mod 4 in {1, 2}
  return std::bit_cast<double>(std::bit_cast<int64_t>(v) ^ flip);
}

/// Largest |x| for which the float32 FastCos keeps its accuracy.
inline constexpr float kFastCosMaxArgFloat = 1e4f;

/// cos(x) in float32 for |x| <= kFastCosMaxArgFloat, absolute error below 2e-7 (tests/core/
/// fast_math_test.cc): the same scheme in single precision, x = q pi/2 + r with a three-part pi/2
/// whose first part has 8 significant bits (q pi/2 exact for |q| < 2^16), then Cephes's minimax
/// polynomials for sinf and cosf on |r| <= pi/4.
inline float FastCos(float x) {
  constexpr float kShifter = 0x1.8p23f;
  const float t = x * static_cast<float>(2.0 / std::numbers::pi) + kShifter;
  const float q = t - kShifter;
  const int32_t quadrant = std::bit_cast<int32_t>(t);  // low bits: q mod 4 (the offset 2^22 is 0 mod 4)
  const float r = ((x - q * 1.5703125f) - q * 4.837512969970703125e-4f) - q * 7.54978995489188216e-8f;
  const float z = r * r;
  const float sin_r = r + r * z * (-1.6666654611e-1f + z * (8.3321608736e-3f + z * -1.9515295891e-4f));
  const float cos_r =
      1.0f - 0.5f * z + z * z * (4.166664568298827e-2f + z * (-1.388731625493765e-3f + z * 2.443315711809948e-5f));
  const float v = (quadrant & 1) ? sin_r : cos_r;
  const int32_t flip = ((quadrant + 1) & 2) << 30;  // negative for q mod 4 in {1, 2}
  return std::bit_cast<float>(std::bit_cast<int32_t>(v) ^ flip);
}

/// FastCos's range for the scalar type of a template.
template <typename Scalar>
constexpr Scalar FastCosMaxArg() {
  if constexpr (sizeof(Scalar) == sizeof(float)) {
    return kFastCosMaxArgFloat;
  } else {
    return kFastCosMaxArg;
  }
}

}  // namespace evb
