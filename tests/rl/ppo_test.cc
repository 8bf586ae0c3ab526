#include "rl/ppo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "core/check.h"
#include "rl/trainer.h"
#include "tests/rl/learner_fixtures.h"
#include "tests/rl/test_util.h"

namespace evb::rl::testing {
namespace {

struct LossCase {
  bool clip_value_loss;
};

class PpoLossTest : public ::testing::TestWithParam<LossCase> {};

TEST_P(PpoLossTest, GradientMatchesCentralDifferencesWithClippedAndUnclippedRows) {
  const GaussianPolicy old = SmallPolicy(1);
  const GaussianPolicy pi = Perturbed(old, 0.15, 2);
  ValueOptions vo;
  vo.hidden = {6};
  const ValueFunction value(3, vo, 3);
  PpoMinibatch mb;
  mb.z = RandomRows(40, 3, 4);
  Rng rng(5);
  mb.act = old.Sample(mb.z, rng);
  mb.old_log_prob = old.LogProb(mb.z, mb.act);
  mb.advantages = RandomVector(40, 6);
  mb.returns = RandomVector(40, 7);
  mb.old_values = value.Predict(mb.z) + RandomVector(40, 8, 0.3);
  PpoOptions options;
  options.entropy_coef = 0.01;
  options.clip_value_loss = GetParam().clip_value_loss;

  Vector grad;
  double clip_fraction = 0.0;
  const double loss = PpoLoss(pi, value.net(), mb, options, &grad, &clip_fraction);
  // both branches of the ratio clip occur in this batch
  EXPECT_GT(clip_fraction, 0.1);
  EXPECT_LT(clip_fraction, 0.9);
  const Eigen::Index np = pi.num_params();
  Vector theta(np + value.net().num_params());
  theta << pi.params(), value.net().params();
  const auto f = [&](const Vector& t) {
    GaussianPolicy p = pi;
    p.SetParams(t.head(np));
    nn::Mlp v = value.net();
    v.SetParams(t.tail(v.num_params()));
    return PpoLoss(p, v, mb, options);
  };
  const Vector numeric = NumericGradient(f, theta);
  for (Eigen::Index k = 0; k < grad.size(); ++k) EXPECT_NEAR(grad[k], numeric[k], FdTolerance(loss)) << k;
}

INSTANTIATE_TEST_SUITE_P(ValueClip, PpoLossTest, ::testing::Values(LossCase{true}, LossCase{false}),
                         [](const auto& p) { return p.param.clip_value_loss ? "clipped" : "plain"; });

TEST(PpoTest, ImprovesThePointMassReturnInAShortRun) {
  // 8 iterations of 2048 steps (10 epochs of 64-row minibatches each) learn to hold the target
  const PointMassRun run(std::make_unique<PpoUpdater>(), 8);
  EXPECT_GT(run.after, run.before + 30.0) << "before " << run.before << " after " << run.after;
  const auto& updater = dynamic_cast<const PpoUpdater&>(run.trainer->updater());
  EXPECT_EQ(updater.updates(), 8);
}

TEST(PpoTest, RejectsBadOptions) {
  PpoOptions o;
  o.clip = 0.0;
  EXPECT_THROW(PpoUpdater{o}, InputError);
  o = PpoOptions{};
  o.minibatch = 0;
  EXPECT_THROW(PpoUpdater{o}, InputError);
}

}  // namespace
}  // namespace evb::rl::testing
