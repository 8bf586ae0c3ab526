#include "learning/rl/ppo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "core/base/check.h"
#include "learning/rl/trainer.h"
#include "tests/learning/rl/learner_fixtures.h"
#include "tests/learning/rl/test_util.h"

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

TEST(PpoTest, TargetKlStopsTheEpochsOnceThePolicyHasMoved) {
  // one batch of random advantages for the point-mass agent
  const Agent start = PointMassAgent(1);
  UpdateBatch batch;
  batch.z = RandomRows(256, 2, 11);
  Rng sample_rng(12);
  batch.act = start.policy.Sample(batch.z, sample_rng);
  batch.old_log_prob = start.policy.LogProb(batch.z, batch.act);
  batch.old_values = start.value.Predict(batch.z);
  batch.advantages = RandomVector(256, 13);
  batch.returns = batch.old_values + batch.advantages;
  const auto update = [&](int epochs, double target_kl) {
    PpoOptions o;
    o.epochs = epochs;
    o.minibatch = 32;
    o.target_kl = target_kl;
    PpoUpdater updater(o);
    Agent agent = start;
    Rng rng(14);
    const UpdateStats stats = updater.Update(agent, batch, rng);
    return std::make_pair(agent, stats);
  };
  // a tiny target stops after the first epoch: the same parameters as a one-epoch update
  const auto [one, one_stats] = update(1, 0.0);
  const auto [stopped, stopped_stats] = update(10, 1e-12);
  EXPECT_EQ(stopped.policy.params(), one.policy.params());
  EXPECT_EQ(stopped.value.net().params(), one.value.net().params());
  EXPECT_EQ(stopped_stats.clip_fraction, one_stats.clip_fraction);
  // an unreachable target changes nothing; ten epochs move the policy further than one
  const auto [ten, ten_stats] = update(10, 0.0);
  const auto [loose, loose_stats] = update(10, 1e6);
  EXPECT_EQ(loose.policy.params(), ten.policy.params());
  EXPECT_GT(ten_stats.kl, one_stats.kl);
}

TEST(PpoTest, RejectsBadOptions) {
  PpoOptions o;
  o.target_kl = -0.01;
  EXPECT_THROW(PpoUpdater{o}, InputError);
  o = PpoOptions{};
  o.clip = 0.0;
  EXPECT_THROW(PpoUpdater{o}, InputError);
  o = PpoOptions{};
  o.minibatch = 0;
  EXPECT_THROW(PpoUpdater{o}, InputError);
}

}  // namespace
}  // namespace evb::rl::testing
