#include "core/metrics.h"

#include <random>

#include <gtest/gtest.h>

#include "core/base/check.h"

namespace evb {
namespace {

double BruteAuc(const Vector& pos, const Vector& neg) {
  double wins = 0;
  for (Eigen::Index i = 0; i < pos.size(); ++i)
    for (Eigen::Index j = 0; j < neg.size(); ++j) wins += pos[i] > neg[j] ? 1.0 : pos[i] == neg[j] ? 0.5 : 0.0;
  return wins / (pos.size() * neg.size());
}

TEST(MetricsTest, AucEqualsPairwiseCountWithTies) {
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<int> coarse(0, 5);  // many ties
  Vector pos(37), neg(23);
  for (auto& v : pos) v = coarse(rng) + 0.5;
  for (auto& v : neg) v = coarse(rng);
  neg[0] = pos[0];
  EXPECT_NEAR(Auc(pos, neg), BruteAuc(pos, neg), 1e-15);
  EXPECT_DOUBLE_EQ(Auc(Vector::Constant(3, 2.0), Vector::Constant(4, 1.0)), 1.0);
  EXPECT_DOUBLE_EQ(Auc(Vector::Constant(3, 1.0), Vector::Constant(4, 1.0)), 0.5);
  EXPECT_THROW(Auc(Vector(), neg), InputError);
}

TEST(MetricsTest, QuantileInterpolatesLikeNumpy) {
  Vector v(5);
  v << 4, 1, 3, 2, 5;
  EXPECT_DOUBLE_EQ(Quantile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.9), 4.6);  // numpy.quantile([1..5], 0.9) = 4.6
  EXPECT_DOUBLE_EQ(Quantile(v, 1.0), 5.0);
}

}  // namespace
}  // namespace evb
