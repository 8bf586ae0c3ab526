// FastExp and FastCos (core/fast_math.h) against the C library on dense grids and random points
// of their ranges, with the bounds the header promises.
#include "core/fast_math.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace evb {
namespace {

TEST(FastMathTest, ExpIsWithin1e14RelativeOverItsRange) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(kFastExpMin, 0.0);
  double worst = 0.0;
  for (int i = 0; i <= 200000; ++i) {
    const double x = i < 100001 ? kFastExpMin * i / 100000.0 : u(rng);
    const double e = std::exp(x);
    worst = std::max(worst, std::abs(FastExp(x) - e) / e);
  }
  EXPECT_LT(worst, 1e-14);
  EXPECT_EQ(FastExp(0.0), 1.0);
  EXPECT_GT(FastExp(kFastExpMin), 0.0);
  EXPECT_TRUE(std::isnormal(FastExp(kFastExpMin)));
}

TEST(FastMathTest, Float32ExpIsWithin3e7RelativeOverItsRange) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> u(kFastExpMinFloat, 0.0f);
  double worst = 0.0;
  for (int i = 0; i <= 200000; ++i) {
    const float x = i < 100001 ? kFastExpMinFloat * static_cast<float>(i) / 100000.0f : u(rng);
    const double e = std::exp(static_cast<double>(x));  // of the float argument, in double
    worst = std::max(worst, std::abs(static_cast<double>(FastExp(x)) - e) / e);
  }
  EXPECT_LT(worst, 3e-7);
  EXPECT_EQ(FastExp(0.0f), 1.0f);
  EXPECT_TRUE(std::isnormal(FastExp(kFastExpMinFloat)));
  // the reduction's boundaries: n changes at odd multiples of ln 2 / 2
  for (int n = -125; n <= 0; ++n) {
    const float x = (static_cast<float>(n) + 0.5f) * std::numbers::ln2_v<float>;
    if (x < kFastExpMinFloat) continue;
    const double e = std::exp(static_cast<double>(x));
    EXPECT_LT(std::abs(static_cast<double>(FastExp(x)) - e) / e, 3e-7) << "x = " << x;
  }
}

TEST(FastMathTest, CosIsWithin1e15AbsoluteOverItsRange) {
  std::mt19937_64 rng(6);
  double worst_small = 0.0, worst_large = 0.0;
  // the range the rff basis sees (|x| up to a few tens), densely, and the rest of the range
  std::uniform_real_distribution<double> small(-60.0, 60.0), large(-kFastCosMaxArg, kFastCosMaxArg);
  for (int i = 0; i < 200000; ++i) {
    const double a = small(rng), b = large(rng);
    worst_small = std::max(worst_small, std::abs(FastCos(a) - std::cos(a)));
    worst_large = std::max(worst_large, std::abs(FastCos(b) - std::cos(b)));
  }
  EXPECT_LT(worst_small, 1e-15);
  EXPECT_LT(worst_large, 1e-15);
  // the quadrant boundaries and signs
  for (int k = -8; k <= 8; ++k) {
    const double x = k * std::numbers::pi / 4.0;
    EXPECT_NEAR(FastCos(x), std::cos(x), 1e-15) << "k=" << k;
  }
  EXPECT_EQ(FastCos(0.0), 1.0);
}

TEST(FastMathTest, FloatCosIsWithin2e7AbsoluteOverItsRange) {
  std::mt19937_64 rng(7);
  double worst_small = 0.0, worst_large = 0.0;
  std::uniform_real_distribution<float> small(-60.0f, 60.0f), large(-kFastCosMaxArgFloat, kFastCosMaxArgFloat);
  for (int i = 0; i < 200000; ++i) {
    const float a = small(rng), b = large(rng);
    // against the double cos of the same float argument: the error of FastCos alone
    worst_small = std::max(worst_small, std::abs(static_cast<double>(FastCos(a)) - std::cos(static_cast<double>(a))));
    worst_large = std::max(worst_large, std::abs(static_cast<double>(FastCos(b)) - std::cos(static_cast<double>(b))));
  }
  EXPECT_LT(worst_small, 2e-7);
  EXPECT_LT(worst_large, 2e-7);
  for (int k = -8; k <= 8; ++k) {
    const float x = static_cast<float>(k * std::numbers::pi / 4.0);
    EXPECT_NEAR(FastCos(x), std::cos(static_cast<double>(x)), 2e-7) << "k=" << k;
  }
  EXPECT_EQ(FastCos(0.0f), 1.0f);
}

}  // namespace
}  // namespace evb
