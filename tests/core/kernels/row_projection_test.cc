// kernels::RowProjection against a float64 product, and its row stability.
#include "core/kernels/row_projection.h"

#include <gtest/gtest.h>

#include "tests/support/random_float.h"

namespace evb::kernels {
namespace {

RowMatrixF Random(Eigen::Index rows, Eigen::Index cols, uint64_t seed) {
  return testing_support::RandomNormalF(rows, cols, seed);
}

class RowProjectionTest : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(RowProjectionTest, MatchesTheFloat64ProductPlusOffsets) {
  const auto [d, f] = GetParam();
  const RowMatrixF w = Random(d, f, 7 + d);
  const Eigen::RowVectorXf b = Random(1, f, 9 + f).row(0);
  const RowProjection projection(w, b);
  ASSERT_EQ(projection.output_dim(), f);
  ASSERT_GE(projection.padded_output_dim(), f);
  const RowMatrixF x = Random(19, d, 3);
  RowMatrixF out(x.rows(), projection.padded_output_dim());
  projection.Apply(x.data(), x.rows(), x.cols(), out.data(), out.cols());
  const Eigen::MatrixXd want = (x.cast<double>() * w.cast<double>()).rowwise() + b.cast<double>();
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    for (Eigen::Index j = 0; j < f; ++j)
      EXPECT_NEAR(out(r, j), want(r, j), 1e-5 * (1.0 + std::abs(want(r, j)))) << "row " << r << " col " << j;
    for (Eigen::Index j = f; j < out.cols(); ++j) EXPECT_EQ(out(r, j), 0.0f) << "padding col " << j;
  }
}

TEST_P(RowProjectionTest, ARowsResultDoesNotDependOnTheRowsBesideIt) {
  const auto [d, f] = GetParam();
  const RowProjection projection(Random(d, f, 1), Random(1, f, 2).row(0));
  const RowMatrixF x = Random(17, d, 4);
  const Eigen::Index width = projection.padded_output_dim();
  RowMatrixF all(x.rows(), width);
  projection.Apply(x.data(), x.rows(), x.cols(), all.data(), width);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    RowMatrixF one(1, width);
    projection.Apply(x.row(r).data(), 1, x.cols(), one.data(), width);
    for (Eigen::Index j = 0; j < f; ++j) ASSERT_EQ(one(0, j), all(r, j)) << "row " << r << " col " << j;
  }
}

// (d, F): one input, the bundled environments' row widths (Hopper 14, HalfCheetah 23, Walker2d
// 23), feature counts around the vector widths
INSTANTIATE_TEST_SUITE_P(Shapes, RowProjectionTest,
                         ::testing::Values(std::pair{1, 1}, std::pair{3, 17}, std::pair{14, 256},
                                           std::pair{23, 64}, std::pair{23, 513}));

}  // namespace
}  // namespace evb::kernels
