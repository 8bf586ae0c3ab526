#include <gtest/gtest.h>

#include <vector>

#include "core/base/check.h"
#include "core/base/serialize.h"
#include "learning/rl/observation_normalizer.h"
#include "tests/learning/rl/test_util.h"

namespace evb::rl {
namespace {

using testing::RandomRows;

TEST(ObservationNormalizerTest, BatchedUpdatesGiveTheMomentsOfAllRows) {
  // columns of different scales and offsets, fed in uneven batches
  RowMatrix x = RandomRows(301, 3, 1);
  x.col(0) = x.col(0) * 100.0 + Eigen::VectorXd::Constant(301, 1e4);
  x.col(2) *= 1e-3;
  ObservationNormalizer dut(3);
  dut.Update(x.topRows(1));
  dut.Update(x.middleRows(1, 150));
  dut.Update(x.bottomRows(150));
  EXPECT_EQ(dut.count(), 301);
  const Vector mean = x.colwise().mean().transpose();
  const Vector var = (x.rowwise() - mean.transpose()).colwise().squaredNorm().transpose() / 301.0;
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(dut.mean()[j], mean[j], 1e-12 * std::abs(mean[j]) + 1e-15);
    EXPECT_NEAR(dut.variance()[j], var[j], 1e-10 * var[j]);
  }
}

TEST(ObservationNormalizerTest, ApplyStandardisesFloorsTheVarianceAndClips) {
  ObservationNormalizer dut(2, /*clip=*/5.0, /*min_variance=*/1e-2);
  // before any update: mean 0, variance 1, so only the clip acts
  RowMatrix x(1, 2);
  x << 7.0, -0.5;
  EXPECT_EQ(dut.Apply(x), (RowMatrix(1, 2) << 5.0, -0.5).finished());
  // column 0 ~ {0, 2} (mean 1, var 1); column 1 constant 3 (var 0, floored to 1e-2: std 0.1)
  RowMatrix rows(2, 2);
  rows << 0.0, 3.0, 2.0, 3.0;
  dut.Update(rows);
  RowMatrix probe(2, 2);
  probe << 2.5, 3.2, -10.0, 2.0;
  const RowMatrix z = dut.Apply(probe);
  EXPECT_NEAR(z(0, 0), 1.5, 1e-15);
  EXPECT_NEAR(z(0, 1), 2.0, 1e-12);
  EXPECT_EQ(z(1, 0), -5.0);
  EXPECT_EQ(z(1, 1), -5.0);
}

TEST(ObservationNormalizerTest, FrozenIgnoresUpdatesAndSaveLoadKeepsEverything) {
  ObservationNormalizer dut(2);
  dut.Update(RandomRows(10, 2, 2));
  dut.set_frozen(true);
  const Vector mean = dut.mean();
  dut.Update(RandomRows(10, 2, 3, 50.0));
  EXPECT_EQ(dut.mean(), mean);
  EXPECT_EQ(dut.count(), 10);
  ByteWriter out;
  dut.Save(out);
  ByteReader in(out.bytes());
  const ObservationNormalizer back = ObservationNormalizer::Load(in);
  EXPECT_TRUE(back == dut);
  EXPECT_TRUE(back.frozen());
  std::vector<uint8_t> bad = out.bytes();
  bad[1] ^= 0xff;
  ByteReader bad_in(bad);
  EXPECT_THROW(ObservationNormalizer::Load(bad_in), FormatError);
}

TEST(ObservationNormalizerTest, RejectsBadInput) {
  EXPECT_THROW(ObservationNormalizer(0), InputError);
  ObservationNormalizer dut(2);
  EXPECT_THROW(dut.Update(RandomRows(3, 3, 1)), InputError);
  RowMatrix nan = RowMatrix::Zero(1, 2);
  nan(0, 1) = std::nan("");
  EXPECT_THROW(dut.Update(nan), InputError);
}

}  // namespace
}  // namespace evb::rl
