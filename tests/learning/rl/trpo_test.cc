#include "learning/rl/trpo.h"

#include <gtest/gtest.h>

#include <memory>

#include "core/base/check.h"
#include "learning/rl/trainer.h"
#include "tests/learning/rl/learner_fixtures.h"
#include "tests/learning/rl/test_util.h"

namespace evb::rl::testing {
namespace {

TEST(ConjugateGradientTest, SolvesASymmetricPositiveDefiniteSystemInNSteps) {
  // A = B B^T + I (5 x 5): CG is exact after 5 steps up to rounding
  const RowMatrix b_rows = RandomRows(5, 5, 1);
  const Matrix a = b_rows * b_rows.transpose() + Matrix::Identity(5, 5);
  const Vector rhs = RandomVector(5, 2);
  const auto apply = [&](const Vector& p, Vector& ap) { ap = a * p; };
  const Vector x = ConjugateGradient(apply, rhs, 5, 0.0);
  EXPECT_LT((a * x - rhs).norm(), 1e-9 * rhs.norm());
  // fewer iterations leave a residual (the check above is not vacuous)
  EXPECT_GT((a * ConjugateGradient(apply, rhs, 2, 0.0) - rhs).norm(), 1e-6);
}

TEST(TrpoTest, SurrogateGradientMatchesCentralDifferencesAwayFromTheOldPolicy) {
  const GaussianPolicy old = SmallPolicy(3);
  // the current policy is a perturbed copy, so the ratios are not 1
  const GaussianPolicy dut = Perturbed(old, 0.2, 4);
  const RowMatrix z = RandomRows(10, 3, 5);
  Rng rng(6);
  const RowMatrix a = old.Sample(z, rng);
  const Vector old_logp = old.LogProb(z, a);
  const Vector adv = RandomVector(10, 7);
  const double entropy_coef = 0.01;
  Vector grad;
  const double value = TrpoSurrogate(dut, z, a, old_logp, adv, entropy_coef, &grad);
  const auto f = [&](const Vector& theta) {
    GaussianPolicy p = dut;
    p.SetParams(theta);
    return TrpoSurrogate(p, z, a, old_logp, adv, entropy_coef);
  };
  const Vector numeric = NumericGradient(f, dut.params());
  for (Eigen::Index k = 0; k < grad.size(); ++k) EXPECT_NEAR(grad[k], numeric[k], FdTolerance(value)) << k;
}

TEST(TrpoTest, AnUpdateImprovesTheSurrogateInsideTheTrustRegion) {
  testing::PointMass env;
  Agent agent = testing::PointMassAgent(8);
  RolloutCollector collector(env);
  Rng rng(9);
  const RolloutBatch batch = collector.Collect(agent, 1024, rng);
  const UpdateBatch ub = PrepareUpdate(agent, batch, 0.97, 0.97);

  const GaussianPolicy before = agent.policy;
  const double value_loss_before = agent.value.MeanSquaredError(ub.z, ub.returns);
  TrpoUpdater dut;
  const UpdateStats s = dut.Update(agent, ub, rng);
  ASSERT_GE(s.line_search_steps, 0);
  // the accepted step: KL within 1.5 max_kl, positive surrogate gain, the reported KL is the real one
  EXPECT_GT(s.kl, 0.0);
  EXPECT_LE(s.kl, 1.5 * 0.01);
  EXPECT_NEAR(s.kl, before.MeanKl(agent.policy, ub.z), 1e-12);
  EXPECT_GT(s.surrogate_gain, 0.0);
  const Vector adv = Standardize(ub.advantages);
  EXPECT_NEAR(TrpoSurrogate(agent.policy, ub.z, ub.act, ub.old_log_prob, adv, 0.0) -
                  TrpoSurrogate(before, ub.z, ub.act, ub.old_log_prob, adv, 0.0),
              s.surrogate_gain, 1e-12);
  // the value function was fitted on the returns
  EXPECT_LT(s.value_loss, value_loss_before);
  EXPECT_EQ(dut.updates(), 1);
}

TEST(TrpoTest, ImprovesThePointMassReturnInAShortRun) {
  // the initial policy's mean action is about 0, so the mass drifts (return ~33 of at most 100);
  // 10 iterations of 1024 steps learn to hold the target
  const PointMassRun run(std::make_unique<TrpoUpdater>(), 10);
  EXPECT_GT(run.after, run.before + 30.0) << "before " << run.before << " after " << run.after;
  EXPECT_EQ(run.trainer->total_steps(), 10 * 1024);
}

TEST(TrpoTest, RejectsBadOptions) {
  TrpoOptions o;
  o.max_kl = 0.0;
  EXPECT_THROW(TrpoUpdater{o}, InputError);
}

}  // namespace
}  // namespace evb::rl::testing
