#include "core/fit.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/base/check.h"
#include "core/metrics.h"
#include "core/io/npy.h"

namespace evb {
namespace {

struct Expert {
  RowMatrix obs, act;
};

Expert Hopper(int rows) {
  const std::string dir = EVB_DATA_DIR;
  Expert e{ReadNpy(dir + "/Hopper-v2.observations.npy"), ReadNpy(dir + "/Hopper-v2.actions.npy")};
  e.obs.conservativeResize(rows, Eigen::NoChange);
  e.act.conservativeResize(rows, Eigen::NoChange);
  return e;
}

TEST(FitTest, CalibratedTauFollowsTheCrossFitRule) {
  const Expert e = Hopper(2000);
  FitConfig config;
  config.estimator = "evb";
  config.options.Set("basis", "poly2");
  config.traj_len = 500;
  config.seed = 3;
  config.tau_rule = TauRule::kCalibrate;
  const RewardModel model = FitRewardModel(e.obs, e.act, config);

  // the same cross-fit by hand: fit on 3 of the 4 trajectories, score the fourth
  const RowMatrix rows = ConcatRows(e.obs, e.act);
  Vector held_out(rows.rows());
  for (int k = 0; k < 4; ++k) {
    const RewardModel fold =
        FitSupportOnly(RowsExceptTrajectory(rows, 500, k), 11, "evb", config.options, config.seed + 1 + k);
    Vector omega, reward;
    fold.Score(rows.middleRows(500 * k, 500), &omega, &reward);
    held_out.segment(500 * k, 500) = omega;
  }
  const double expected_tau = -std::log(0.9) / Quantile(held_out, 0.9);
  EXPECT_NEAR(model.transform().tau, expected_tau, 1e-12 * expected_tau);
  EXPECT_EQ(model.info().tau_rule, "calibrated");
  // 90% of the held-out expert rows get reward >= 0.9
  const Vector reward = model.transform().Apply(held_out);
  EXPECT_NEAR((reward.array() >= 0.9 - 1e-12).cast<double>().mean(), 0.9, 1.0 / 2000);
  ASSERT_EQ(model.info().held_out_reward_quantiles.size(), 3u);
  EXPECT_NEAR(model.info().held_out_reward_quantiles[0], 0.9, 0.01);
  // in-sample scores are optimistic: the median in-sample reward is at least the held-out one
  EXPECT_GE(model.info().in_sample_reward_quantiles[1], model.info().held_out_reward_quantiles[1]);
}

TEST(FitTest, FixedTauAndThePaperDefault) {
  const Expert e = Hopper(1000);
  FitConfig config;
  config.traj_len = 500;
  config.tau_rule = TauRule::kFixed;
  config.tau = 2.5;
  EXPECT_EQ(FitRewardModel(e.obs, e.act, config).transform().tau, 2.5);
  config.tau_rule = TauRule::kDefault;
  config.options.Set("basis", "paper-linear");
  const RewardModel paper = FitRewardModel(e.obs, e.act, config);
  EXPECT_EQ(paper.transform().tau, 1.0);
  EXPECT_EQ(paper.transform().power, 2.0);
  EXPECT_EQ(paper.info().tau_rule, "fixed");
  EXPECT_TRUE(paper.standardizer().is_identity());
}

TEST(FitTest, BadDataIsRefusedWithTheReason) {
  Expert e = Hopper(1000);
  FitConfig config;
  config.traj_len = 500;
  e.obs(123, 4) = std::nan("");
  try {
    FitRewardModel(e.obs, e.act, config);
    FAIL();
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("row 123, column 4"), std::string::npos) << err.what();
  }
  e = Hopper(1000);
  config.traj_len = 300;
  EXPECT_THROW(FitRewardModel(e.obs, e.act, config), InputError);  // not whole trajectories
  config.traj_len = 1000;
  config.tau_rule = TauRule::kCalibrate;
  EXPECT_THROW(FitRewardModel(e.obs, e.act, config), InputError);  // one trajectory cannot be held out
  RowMatrix short_act = e.act.topRows(999);
  config.tau_rule = TauRule::kDefault;
  EXPECT_THROW(FitRewardModel(e.obs, short_act, config), InputError);
}

TEST(FitTest, SameSeedSameModel) {
  const Expert e = Hopper(1000);
  FitConfig config;
  config.traj_len = 500;
  config.options.Set("features", "64");
  const RewardModel a = FitRewardModel(e.obs, e.act, config);
  const RewardModel b = FitRewardModel(e.obs, e.act, config);
  Vector oa, ra, ob, rb;
  const RowMatrix rows = ConcatRows(e.obs, e.act);
  a.Score(rows, &oa, &ra);
  b.Score(rows, &ob, &rb);
  EXPECT_EQ(oa, ob);
  EXPECT_EQ(ra, rb);
}

}  // namespace
}  // namespace evb
