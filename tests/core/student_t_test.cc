#include "core/student_t.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/base/check.h"

namespace evb {
namespace {

TEST(StudentTTest, QuantilesMatchTables) {
  // reference values: R's qt (scipy's t.ppf agrees to about 1e-10)
  EXPECT_NEAR(StudentTQuantile(0.975, 1), 12.70620473617471, 1e-9);
  EXPECT_NEAR(StudentTQuantile(0.975, 10), 2.228138851986273, 1e-9);
  EXPECT_NEAR(StudentTQuantile(0.975, 30), 2.042272456301238, 1e-9);
  EXPECT_NEAR(StudentTQuantile(0.95, 5), 2.015048372669157, 1e-9);
  EXPECT_NEAR(StudentTQuantile(0.975, 3743), 1.9605979747849538, 1e-9);
  EXPECT_NEAR(StudentTQuantile(0.975, 1e7), 1.959964221767205, 1e-7);
  EXPECT_NEAR(StudentTQuantile(0.025, 10), -2.228138851986273, 1e-9);
}

TEST(StudentTTest, CdfIsSymmetricAndInvertsTheQuantile) {
  for (double df : {1.0, 2.5, 7.0, 100.0}) {
    EXPECT_NEAR(StudentTCdf(0.0, df), 0.5, 1e-15);
    EXPECT_NEAR(StudentTCdf(1.3, df) + StudentTCdf(-1.3, df), 1.0, 1e-14);
    for (double p : {0.01, 0.3, 0.9, 0.999}) EXPECT_NEAR(StudentTCdf(StudentTQuantile(p, df), df), p, 1e-12);
  }
  // df = 1 is the Cauchy distribution: F(t) = 1/2 + atan(t)/pi
  EXPECT_NEAR(StudentTCdf(2.0, 1.0), 0.5 + std::atan(2.0) / std::numbers::pi, 1e-13);
}

TEST(StudentTTest, BadArgumentsThrow) {
  EXPECT_THROW(StudentTQuantile(0.0, 5), InputError);
  EXPECT_THROW(StudentTQuantile(1.0, 5), InputError);
  EXPECT_THROW(StudentTQuantile(0.5, 0), InputError);
}

}  // namespace
}  // namespace evb
