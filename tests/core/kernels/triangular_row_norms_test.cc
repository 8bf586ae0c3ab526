// kernels::TriangularRowNorms against a float64 product, and its row stability: a row's result is
// bit-identical alone, in any tile position and in any batch.
#include "core/kernels/triangular_row_norms.h"

#include <gtest/gtest.h>

#include "tests/support/random_float.h"

namespace evb::kernels {
namespace {

// p x p; the lower triangle is not zero on purpose: the kernel must ignore it
MatrixF RandomUpper(Eigen::Index p, uint64_t seed) { return testing_support::RandomNormalF(p, p, seed); }

RowMatrixF RandomRows(Eigen::Index n, Eigen::Index p, uint64_t seed) { return testing_support::RandomNormalF(n, p, seed); }

class TriangularRowNormsTest : public ::testing::TestWithParam<int> {};

TEST_P(TriangularRowNormsTest, MatchesTheFloat64ProductOfTheUpperTriangle) {
  const Eigen::Index p = GetParam();
  const MatrixF u = RandomUpper(p, 11 + p);
  const RowMatrixF x = RandomRows(29, p, 5 + p);
  const TriangularRowNorms kernel(u);
  ASSERT_EQ(kernel.dim(), p);
  std::vector<double> out(static_cast<size_t>(x.rows()), -1.0);
  kernel.Apply(x.data(), x.rows(), x.cols(), out.data());
  const Eigen::MatrixXd upper = u.cast<double>().triangularView<Eigen::Upper>();
  const Eigen::MatrixXd z = x.cast<double>() * upper;
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const double want = z.row(r).norm();
    // float32 chains of p terms: a relative error of a few 1e-6 at these sizes
    EXPECT_NEAR(out[static_cast<size_t>(r)], want, 2e-5 * want) << "p " << p << " row " << r;
  }
}

TEST_P(TriangularRowNormsTest, ARowsResultDoesNotDependOnTheRowsBesideIt) {
  const Eigen::Index p = GetParam();
  const TriangularRowNorms kernel(RandomUpper(p, 3 * p));
  const Eigen::Index n = 31;
  // rows far apart in memory (a stride beyond p), as in a block of a larger matrix
  const RowMatrixF x = RandomRows(n, p + 7, 17 + p);
  std::vector<double> all(n);
  kernel.Apply(x.data(), n, x.cols(), all.data());
  for (Eigen::Index len = 1; len <= 13; ++len)
    for (Eigen::Index begin = 0; begin + len <= n; begin += len) {
      std::vector<double> part(static_cast<size_t>(len));
      kernel.Apply(x.data() + begin * x.cols(), len, x.cols(), part.data());
      for (Eigen::Index i = 0; i < len; ++i)
        ASSERT_EQ(part[static_cast<size_t>(i)], all[static_cast<size_t>(begin + i)])
            << "p " << p << " rows [" << begin << ", " << begin + len << ") row " << begin + i;
    }
}

// sizes around the panel widths (16, 32, 64 columns in the builds' vector widths) and the
// sieve's p (257 for 256 features)
INSTANTIATE_TEST_SUITE_P(Sizes, TriangularRowNormsTest, ::testing::Values(1, 2, 15, 16, 17, 63, 64, 65, 130, 257));

TEST(TriangularRowNormsTest, ZeroRowsAndZeroFactorGiveZero) {
  const TriangularRowNorms kernel(MatrixF::Zero(40, 40));
  const RowMatrixF x = RandomRows(3, 40, 1);
  std::vector<double> out(3, -1.0);
  kernel.Apply(x.data(), 3, 40, out.data());
  for (double o : out) EXPECT_EQ(o, 0.0);
  kernel.Apply(x.data(), 0, 40, out.data());  // no rows: nothing written
  EXPECT_EQ(out[0], 0.0);
}

}  // namespace
}  // namespace evb::kernels
