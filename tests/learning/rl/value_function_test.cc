#include "learning/rl/value_function.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/base/serialize.h"
#include "tests/learning/rl/test_util.h"

namespace evb::rl::testing {
namespace {

ValueOptions SmallOptions() {
  ValueOptions o;
  o.hidden = {8, 8};
  return o;
}

TEST(ValueFunctionTest, LossGradientMatchesCentralDifferences) {
  const ValueFunction dut(3, SmallOptions(), 1);
  const RowMatrix z = RandomRows(9, 3, 2);
  const Vector targets = RandomVector(9, 3);
  Vector grad;
  const double loss = dut.MeanSquaredError(z, targets, &grad);
  const auto f = [&](const Vector& theta) {
    ValueFunction v = dut;
    v.mutable_net().SetParams(theta);
    return v.MeanSquaredError(z, targets);
  };
  const Vector numeric = NumericGradient(f, dut.net().params());
  for (Eigen::Index k = 0; k < grad.size(); ++k) EXPECT_NEAR(grad[k], numeric[k], FdTolerance(loss)) << k;
}

TEST(ValueFunctionTest, FitRegressesASmoothTargetAndKeepsItsAdamState) {
  ValueFunction dut(2, SmallOptions(), 4);
  const RowMatrix z = RandomRows(512, 2, 5);
  const Vector targets = (z.col(0).array().sin() + 0.5 * z.col(1).array()).matrix();
  const double before = dut.MeanSquaredError(z, targets);
  Rng rng(6);
  double after = before;
  for (int fit = 0; fit < 10; ++fit) after = dut.Fit(z, targets, rng);
  // 10 fits x 5 epochs x 8 minibatches of Adam steps
  EXPECT_EQ(dut.optimizer().steps(), 10 * 5 * 8);
  EXPECT_LT(after, 0.2 * before);
  // round trip keeps network and optimiser
  ByteWriter out;
  dut.Save(out);
  ByteReader in(out.bytes());
  const ValueFunction back = ValueFunction::Load(in);
  EXPECT_TRUE(back.net() == dut.net());
  EXPECT_EQ(back.optimizer().steps(), dut.optimizer().steps());
  EXPECT_EQ(back.optimizer().second_moment(), dut.optimizer().second_moment());
}

}  // namespace
}  // namespace evb::rl::testing
