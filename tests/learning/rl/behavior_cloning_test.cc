#include "learning/rl/behavior_cloning.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/base/check.h"
#include "tests/learning/rl/test_util.h"

namespace evb::rl::testing {
namespace {

// expert rows: actions a smooth function of the observation plus a little noise
void ExpertRows(RowMatrix* obs, RowMatrix* act) {
  *obs = RandomRows(1000, 3, 1);
  obs->col(0) = obs->col(0) * 10.0 + Vector::Constant(1000, 5.0);  // an unnormalised column
  act->resize(1000, 2);
  const RowMatrix noise = RandomRows(1000, 2, 2, 0.05);
  for (Eigen::Index i = 0; i < 1000; ++i) {
    (*act)(i, 0) = std::tanh(0.1 * ((*obs)(i, 0) - 5.0) + (*obs)(i, 1)) + noise(i, 0);
    (*act)(i, 1) = 0.5 * (*obs)(i, 2) + noise(i, 1);
  }
}

Agent SmallAgent() {
  PolicyOptions po;
  po.hidden = {32, 32};
  ValueOptions vo;
  vo.hidden = {4};
  return Agent::Make(3, 2, po, vo, 3);
}

TEST(BehaviorCloningTest, MeanSquaredErrorGradientMatchesCentralDifferences) {
  PolicyOptions po;
  po.hidden = {5};
  po.output_scale = 1.0;
  const GaussianPolicy p(3, 2, po, 4);
  const RowMatrix z = RandomRows(8, 3, 5), a = RandomRows(8, 2, 6);
  for (BcLoss kind : {BcLoss::kMeanSquaredError, BcLoss::kNegativeLogLikelihood}) {
    Vector grad;
    const double loss = BcLossValue(p, z, a, kind, &grad);
    const auto f = [&](const Vector& theta) {
      GaussianPolicy q = p;
      q.SetParams(theta);
      return BcLossValue(q, z, a, kind);
    };
    const Vector numeric = NumericGradient(f, p.params());
    for (Eigen::Index k = 0; k < grad.size(); ++k) EXPECT_NEAR(grad[k], numeric[k], FdTolerance(loss)) << k;
  }
}

TEST(BehaviorCloningTest, LogLikelihoodCloningFitsTheExpertsActions) {
  RowMatrix obs, act;
  ExpertRows(&obs, &act);
  Agent agent = SmallAgent();
  const double mse_before = (agent.policy.Mean(agent.normalizer.Apply(obs)) - act).squaredNorm() / 1000;
  BcOptions options;
  options.seed = 7;
  const BcReport report = BehaviorClone(agent, obs, act, options);
  ASSERT_EQ(report.loss.size(), 21u);
  // the negative log-likelihood falls, and the mean action approaches the expert's
  EXPECT_LT(report.loss.back(), report.loss.front() - 1.0);
  const double mse_after = (agent.policy.Mean(agent.normalizer.Apply(obs)) - act).squaredNorm() / 1000;
  EXPECT_LT(mse_after, 0.1 * mse_before);
  // the normaliser was fitted on the expert states
  EXPECT_EQ(agent.normalizer.count(), 1000);
  EXPECT_NEAR(agent.normalizer.mean()[0], obs.col(0).mean(), 1e-9);
  // the same seed repeats the run bit for bit
  Agent again = SmallAgent();
  BehaviorClone(again, obs, act, options);
  EXPECT_TRUE(again.policy == agent.policy);
}

TEST(BehaviorCloningTest, MeanSquaredErrorCloningLeavesTheLogStd) {
  RowMatrix obs, act;
  ExpertRows(&obs, &act);
  Agent agent = SmallAgent();
  BcOptions options;
  options.loss = BcLoss::kMeanSquaredError;
  options.epochs = 10;
  const BcReport report = BehaviorClone(agent, obs, act, options);
  EXPECT_LT(report.loss.back(), 0.1 * report.loss.front());
  EXPECT_EQ(agent.policy.log_std(), Vector::Zero(2));
}

TEST(BehaviorCloningTest, RejectsMismatchedRows) {
  Agent agent = SmallAgent();
  EXPECT_THROW(BehaviorClone(agent, RandomRows(5, 3, 1), RandomRows(4, 2, 1), {}), InputError);
  EXPECT_THROW(BehaviorClone(agent, RandomRows(5, 4, 1), RandomRows(5, 2, 1), {}), InputError);
}

}  // namespace
}  // namespace evb::rl::testing
