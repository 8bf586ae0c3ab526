// kernels::Exp2Reduced against std::exp2; kernels::GaussianSums against a float64 direct sum
// (both exponential paths), its handling of the last panel's padding and of rows far from every
// reference row, and its row stability: a query's sum is bit-identical alone and in any batch.
#include "core/kernels/gaussian_sums.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/kernels/exp2_reduced.h"
#include "tests/support/random_float.h"

namespace evb::kernels {
namespace {

// n x k rows of N(0, scale^2) (in bandwidth units: scale 2.5 is about Scott's on 4000 rows)
RowMatrix RandomRows(Eigen::Index n, Eigen::Index k, double scale, uint64_t seed) {
  return (testing_support::RandomNormalF(n, k, seed).cast<double>() * scale).eval();
}

double DirectSum(const RowMatrix& ref, const Eigen::Ref<const Eigen::RowVectorXd>& u) {
  double s = 0.0;
  for (Eigen::Index i = 0; i < ref.rows(); ++i) s += std::exp(-0.5 * (ref.row(i) - u).squaredNorm());
  return s;
}

std::vector<double> Apply(const GaussianSums& g, const RowMatrix& u, bool portable) {
  std::vector<double> out(static_cast<size_t>(u.rows()), -1.0);
  if (portable) {
    g.ApplyPortable(u, out.data());
  } else {
    g.Apply(u, out.data());
  }
  return out;
}

struct Shape {
  Eigen::Index n;  // reference rows (not a multiple of 16: the last panel is padded)
  Eigen::Index k;
};

std::string ShapeName(const ::testing::TestParamInfo<Shape>& p) {
  std::ostringstream s;
  s << "n" << p.param.n << "_k" << p.param.k;
  return s.str();
}

TEST(Exp2ReducedTest, IsWithin3e7RelativeOnItsInterval) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  double worst = 0.0;
  for (int i = 0; i <= 200000; ++i) {
    const float f = i < 100001 ? -0.5f + static_cast<float>(i) / 100000.0f : u(rng);
    const double e = std::exp2(static_cast<double>(f));
    worst = std::max(worst, std::abs(static_cast<double>(Exp2Reduced(f)) - e) / e);
  }
  EXPECT_LT(worst, 3e-7);
  EXPECT_NEAR(Exp2Reduced(0.0f), 1.0f, 2e-7f);
}

class GaussianSumsTest : public ::testing::TestWithParam<Shape> {};

TEST_P(GaussianSumsTest, MatchesTheFloat64DirectSumOnBothPaths) {
  const auto [n, k] = GetParam();
  const RowMatrix ref = RandomRows(n, k, 2.5, 7 + n + k);
  // queries near the rows (an expert row plus a little noise) and in the tails
  RowMatrix u(23, k);
  const RowMatrix noise = RandomRows(23, k, 0.3, 11 + k);
  for (Eigen::Index q = 0; q < u.rows(); ++q) u.row(q) = ref.row((q * 37) % n) * (q % 3 == 0 ? 1.5 : 1.0) + noise.row(q);
  const GaussianSums g(ref);
  ASSERT_EQ(g.rows(), n);
  ASSERT_EQ(g.cols(), k);
  for (const bool portable : {false, true}) {
    const std::vector<double> got = Apply(g, u, portable);
    for (Eigen::Index q = 0; q < u.rows(); ++q) {
      const double want = DirectSum(ref, u.row(q));
      ASSERT_GT(want, 1e-20);
      // per term: 3e-7 from 2^f, a few float roundings of |u - r|^2 (relative to E, so larger for
      // the far terms, which weigh little); the lanes are summed in double every 512 rows
      EXPECT_NEAR(got[static_cast<size_t>(q)], want, 2e-6 * want)
          << "n " << n << " k " << k << " query " << q << (portable ? " (portable)" : "");
    }
  }
}

TEST_P(GaussianSumsTest, AQuerysSumDoesNotDependOnTheQueriesBesideIt) {
  const auto [n, k] = GetParam();
  const GaussianSums g(RandomRows(n, k, 2.5, 3 * n + k));
  const RowMatrix u = RandomRows(11, k, 2.0, 5 * k);  // 11: two groups of four and a short one
  for (const bool portable : {false, true}) {
    const std::vector<double> batch = Apply(g, u, portable);
    for (Eigen::Index q = 0; q < u.rows(); ++q) {
      const std::vector<double> alone = Apply(g, u.middleRows(q, 1), portable);
      EXPECT_EQ(alone[0], batch[static_cast<size_t>(q)]) << "query " << q;
      // and at another place of another batch: after three others, in a group of its own kind
      RowMatrix shifted(4, k);
      shifted.topRows(3) = u.bottomRows(3);
      shifted.row(3) = u.row(q);
      EXPECT_EQ(Apply(g, shifted, portable)[3], batch[static_cast<size_t>(q)]) << "query " << q;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, GaussianSumsTest,
                         ::testing::Values(Shape{1, 1}, Shape{17, 5}, Shape{1000, 5}, Shape{4000, 5}, Shape{301, 14},
                                           Shape{600, 3}),
                         ShapeName);

TEST(GaussianSumsFarTest, ARowFarFromEveryReferenceRowSumsToATinyFiniteNumber) {
  const RowMatrix ref = RandomRows(100, 5, 1.0, 19);
  const GaussianSums g(ref);
  RowMatrix u = RowMatrix::Constant(3, 5, 0.0);
  u(0, 0) = 30.0;   // terms near e^-450: below float32's range, so 0 (or subnormal, portable)
  u(1, 0) = 1e6;    // |u - r|^2 ~ 1e12
  u(2, 0) = 1e14;   // near the padding rows' coordinate; its square overflows nothing
  for (const bool portable : {false, true}) {
    const std::vector<double> got = Apply(g, u, portable);
    for (size_t q = 0; q < got.size(); ++q) {
      EXPECT_TRUE(std::isfinite(got[q])) << q;
      EXPECT_GE(got[q], 0.0) << q;
      EXPECT_LT(got[q], 1e-35) << q;  // at most 100 terms of 2^-126 on the portable path
    }
  }
  // one reference row: no padding row may add to a near query's sum
  const RowMatrix one = RowMatrix::Constant(1, 5, 0.5);
  const GaussianSums g1(one);
  const RowMatrix at = RowMatrix::Constant(1, 5, 0.5);
  EXPECT_NEAR(Apply(g1, at, false)[0], 1.0, 3e-7);
  EXPECT_NEAR(Apply(g1, at, true)[0], 1.0, 3e-7);
}

}  // namespace
}  // namespace evb::kernels
