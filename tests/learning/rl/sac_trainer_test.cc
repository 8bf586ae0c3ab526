#include "learning/rl/sac_trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/base/check.h"
#include "tests/learning/rl/counting_env.h"
#include "tests/learning/rl/point_mass_env.h"

namespace evb::rl {
namespace {

namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) {
  const fs::path dir = fs::path(EVB_BINARY_DIR) / "sac_trainer_test" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

SacTrainerOptions SmallOptions() {
  SacTrainerOptions o;
  o.sac.hidden = {32, 32};
  o.sac.batch_size = 64;
  o.sac.actor_lr = 1e-3f;
  o.sac.critic_lr = 1e-3f;
  o.sac.alpha_lr = 1e-3f;
  o.sac.initial_alpha = 0.1f;
  o.random_steps = 500;
  o.update_after = 200;
  o.steps_per_iteration = 500;
  o.eval_every = 0;
  return o;
}

TEST(SacTrainerTest, LearnsToHoldThePointMassAtTheTarget) {
  testing::PointMass env, eval_env;
  SacTrainer trainer(env, eval_env, nullptr, SmallOptions(), 1);
  double before = 0, after = 0, sd = 0;
  MeanStd(trainer.Evaluate(20, 500), &before, &sd);
  for (int k = 0; k < 16; ++k) trainer.RunIteration();  // 8000 steps, 7800 updates
  MeanStd(trainer.Evaluate(20, 500), &after, &sd);
  // doing nothing scores about 44 (x stays near x0 ~ U(-2, 2)); driving x to 0 and holding it ~85
  EXPECT_LT(before, 60);
  EXPECT_GT(after, 75) << "before training " << before;
}

TEST(SacTrainerTest, OnlyTrueTerminationsAreTerminalAndActionsStayInBounds) {
  // episodes of CountingEnv terminate at step 3 (terminal) or, with terminate_at 0, are
  // truncated at step 4 (not terminal: bootstrapped from the real last observation)
  for (const int terminate_at : {3, 0}) {
    testing::CountingEnv env(4, terminate_at), eval_env(4, terminate_at);
    SacTrainerOptions o = SmallOptions();
    o.sac.hidden = {4};
    o.steps_per_iteration = 100;
    o.random_steps = 50;
    o.update_after = 10;
    int scored = 0;
    CallbackRewardSource rewards("test", [&](RowsRef obs, RowsRef act, Vector* r) {
      // the executed action, inside CountingEnv's bounds [-0.5, 0.5]
      EXPECT_TRUE((act.array().abs() <= 0.5).all());
      scored += static_cast<int>(obs.rows());
      *r = obs.col(0).array() + 100.0;  // a learned reward that differs from the true one
    });
    SacTrainer trainer(env, eval_env, &rewards, o, 2);
    trainer.RunIteration();
    EXPECT_EQ(scored, 100);  // every transition scored once
    ReplayBatch b;
    Rng rng(3);
    trainer.buffer().Sample(400, rng, &b);
    for (int i = 0; i < 400; ++i) {
      const float k_next = b.next_obs(i, 0);
      EXPECT_EQ(k_next, b.obs(i, 0) + 1) << "s' is the step's own next observation";
      EXPECT_EQ(b.terminal[i], terminate_at > 0 && k_next == terminate_at ? 1.0f : 0.0f) << "k' " << k_next;
      EXPECT_FLOAT_EQ(b.reward[i], b.obs(i, 0) + 100.0f);  // the source's reward, not the true one
    }
  }
}

TEST(SacTrainerTest, LogRewardIsStoredFlooredAndSetsTheAbsorbingReward) {
  testing::CountingEnv env(4, 3), eval_env(4, 3);
  SacTrainerOptions o = SmallOptions();
  o.sac.hidden = {4};
  o.steps_per_iteration = 50;
  o.log_reward_floor = 1e-3;
  // rewards exp(-k) for the k-th observation: 1, e^-1, e^-2 (e^-7 would fall under the floor)
  CallbackRewardSource rewards("test", [](RowsRef obs, RowsRef, Vector* r) {
    *r = (-obs.col(0).array() * (obs.col(0).array() < 2.5).cast<double>() - 7.0 * (obs.col(0).array() >= 2.5).cast<double>()).exp();
  });
  SacTrainer trainer(env, eval_env, &rewards, o, 5);
  EXPECT_FLOAT_EQ(trainer.sac().options().absorbing_reward, std::log(1e-3f));
  trainer.RunIteration();
  ReplayBatch b;
  Rng rng(6);
  trainer.buffer().Sample(200, rng, &b);
  for (int i = 0; i < 200; ++i) {
    const float k = b.obs(i, 0);
    EXPECT_NEAR(b.reward[i], k < 2.5f ? -k : std::log(1e-3f), 1e-5) << "k " << k;
  }
  o.log_reward_floor = 1.0;
  EXPECT_THROW(SacTrainer(env, eval_env, &rewards, o, 5), InputError);
}

TEST(SacTrainerTest, CappedRewardIsStoredAsMinOverTheCapAndAppliesToDemonstrationsToo) {
  testing::CountingEnv env(4, 3), eval_env(4, 3);
  SacTrainerOptions o = SmallOptions();
  o.sac.hidden = {4};
  o.steps_per_iteration = 50;
  o.reward_cap = 0.5;
  // rewards 0.8, 0.6, 0.4, 0.2 for observations k = 0, 1, 2, 3: the first two reach the cap
  CallbackRewardSource rewards("test", [](RowsRef obs, RowsRef, Vector* r) {
    *r = (0.8 - 0.2 * obs.col(0).array()).matrix();
  });
  SacTrainer trainer(env, eval_env, &rewards, o, 5);
  // two 2-row demonstration trajectories (obs k = 0, 1 and 2, 3): one transition each
  RowMatrix demo_obs(4, env.obs_dim()), demo_act = RowMatrix::Zero(4, env.act_dim());
  demo_obs.setZero();
  for (int i = 0; i < 4; ++i) demo_obs(i, 0) = i;
  ASSERT_EQ(trainer.AddDemonstrations(demo_obs, demo_act, 2), 2);
  trainer.RunIteration();
  ReplayBatch b;
  Rng rng(6);
  trainer.buffer().Sample(300, rng, &b);
  bool saw_capped = false, saw_below = false;
  for (int i = 0; i < 300; ++i) {
    const float k = b.obs(i, 0);
    const double raw = 0.8 - 0.2 * k;
    EXPECT_NEAR(b.reward[i], std::min(raw, 0.5) / 0.5, 1e-6) << "k " << k;
    saw_capped |= raw >= 0.5;
    saw_below |= raw < 0.5;
  }
  EXPECT_TRUE(saw_capped && saw_below);
  o.reward_cap = 0.0;
  EXPECT_THROW(SacTrainer(env, eval_env, &rewards, o, 5), InputError);
  o.reward_cap = 1.5;
  EXPECT_THROW(SacTrainer(env, eval_env, &rewards, o, 5), InputError);
}

TEST(SacTrainerTest, SmoothRewardIsMixedInBeforeTheCapAndBadSettingsAreRefused) {
  testing::CountingEnv env(4, 3), eval_env(4, 3);
  SacTrainerOptions o = SmallOptions();
  o.sac.hidden = {4};
  o.steps_per_iteration = 50;
  o.smooth_reward_weight = 0.5;
  o.smooth_reward_power = 0.25;
  o.reward_cap = 0.9;
  // rewards exp(-4k) for observations k = 0, 1, 2: 1, 0.018, 0.00034; their fourth roots 1, e^-1, e^-2
  CallbackRewardSource rewards(
      "test", [](RowsRef obs, RowsRef, Vector* r) { *r = (-4.0 * obs.col(0).array()).exp().matrix(); });
  SacTrainer trainer(env, eval_env, &rewards, o, 5);
  trainer.RunIteration();
  ReplayBatch b;
  Rng rng(6);
  trainer.buffer().Sample(200, rng, &b);
  bool saw[3] = {false, false, false};
  for (int i = 0; i < 200; ++i) {
    const int k = static_cast<int>(b.obs(i, 0));
    ASSERT_GE(k, 0);
    ASSERT_LE(k, 2);
    saw[k] = true;
    const double mixed = (std::exp(-4.0 * k) + 0.5 * std::exp(-1.0 * k)) / 1.5;  // k = 0: 1, over the cap
    EXPECT_NEAR(b.reward[i], std::min(mixed, 0.9) / 0.9, 1e-6) << "k " << k;
  }
  EXPECT_TRUE(saw[0] && saw[1] && saw[2]);
  o.smooth_reward_weight = -0.1;
  EXPECT_THROW(SacTrainer(env, eval_env, &rewards, o, 5), InputError);
  o.smooth_reward_weight = 0.5;
  for (const double bad : {0.0, 1.0, -0.5}) {
    o.smooth_reward_power = bad;
    EXPECT_THROW(SacTrainer(env, eval_env, &rewards, o, 5), InputError) << bad;
  }
}

// demonstration replay: each trajectory's consecutive rows become transitions (the last row has
// no successor), with the source's reward, the action mapped from the bounds onto (-1, 1) and
// clipped, none terminal; refused without a learned reward, after the first step or for shapes
// that do not fit
TEST(SacTrainerTest, DemonstrationsEnterTheBufferAsTransitionsWithTheLearnedReward) {
  testing::CountingEnv env(4, 3), eval_env(4, 3);  // obs 2 wide, one action in [-0.5, 0.5]
  SacTrainerOptions o = SmallOptions();
  o.sac.hidden = {4};
  o.steps_per_iteration = 50;
  CallbackRewardSource rewards("test", [](RowsRef obs, RowsRef, Vector* r) { *r = 0.01 * obs.col(0); });
  RowMatrix obs(6, 2), act(6, 1);
  for (int i = 0; i < 6; ++i) {
    obs(i, 0) = (i < 3 ? 0 : 10) + i % 3;  // trajectories 0, 1, 2 and 10, 11, 12
    obs(i, 1) = -1;
    act(i, 0) = 0.25 * (i % 3) - 0.25 + (i == 5 ? 1.0 : 0.0);  // -0.25, 0, 0.25; the last beyond the bound
  }
  SacTrainer trainer(env, eval_env, &rewards, o, 5);
  EXPECT_EQ(trainer.AddDemonstrations(obs, act, 3), 4);
  EXPECT_EQ(trainer.buffer().size(), 4);
  ReplayBatch b;
  Rng rng(6);
  trainer.buffer().Sample(100, rng, &b);
  for (int i = 0; i < 100; ++i) {
    const float k = b.obs(i, 0);
    ASSERT_TRUE(k == 0 || k == 1 || k == 10 || k == 11) << k;  // 2 and 12 end their trajectories
    EXPECT_EQ(b.next_obs(i, 0), k + 1);
    EXPECT_FLOAT_EQ(b.reward[i], 0.01f * k);
    EXPECT_EQ(b.terminal[i], 0.0f);
    const int step = static_cast<int>(k) % 10;
    EXPECT_FLOAT_EQ(b.act(i, 0), step == 0 ? -0.5f : 0.0f);  // -0.25 and 0 in [-0.5, 0.5] onto (-1, 1)
  }
  EXPECT_THROW(trainer.AddDemonstrations(obs, act, 3), InputError);  // once, on a fresh buffer
  SacTrainer no_model(env, eval_env, nullptr, o, 5);
  EXPECT_THROW(no_model.AddDemonstrations(obs, act, 3), InputError);
  SacTrainer fresh(env, eval_env, &rewards, o, 5);
  EXPECT_THROW(fresh.AddDemonstrations(obs, act, 4), InputError);  // 4 does not divide 6
  EXPECT_THROW(fresh.AddDemonstrations(obs, RowMatrix(5, 1), 3), InputError);
  EXPECT_THROW(fresh.AddDemonstrations(RowMatrix(6, 3), act, 3), InputError);
  // an action beyond the bound (row 5: 1.25) is stored at the bound; row 5 ends its trajectory
  // above, so here rows 5 and 4 make a trajectory of two rows, 5 first
  RowMatrix obs2 = obs.bottomRows(2).colwise().reverse(), act2 = act.bottomRows(2).colwise().reverse();
  EXPECT_EQ(fresh.AddDemonstrations(obs2, act2, 2), 1);
  fresh.buffer().Sample(1, rng, &b);
  EXPECT_EQ(b.obs(0, 0), 12.0f);
  EXPECT_FLOAT_EQ(b.act(0, 0), 1.0f);
}

// with a demonstration share the expert's transitions stay in a buffer of their own (the agent's
// buffer gets only the agent's steps, however long it runs) and a checkpoint keeps them
TEST(SacTrainerTest, ADemonstrationShareKeepsTheExpertApartAndThroughACheckpoint) {
  const std::string dir = FreshDir("demo_share");
  // episodes of 4 steps (truncated), so an iteration of 40 ends one and a resumed run (which
  // starts a new episode) steps exactly as the original does
  testing::CountingEnv env(4, 0), eval_env(4, 0);
  SacTrainerOptions o = SmallOptions();
  o.sac.hidden = {4};
  o.chunk_steps = 10;
  o.steps_per_iteration = 40;
  o.update_after = 20;
  o.demo_share = 0.25;
  CallbackRewardSource rewards("test", [](RowsRef obs, RowsRef, Vector* r) { *r = 0.01 * obs.col(0); });
  RowMatrix obs(6, 2), act(6, 1);
  for (int i = 0; i < 6; ++i) {
    obs(i, 0) = 10 + i;  // 10..15, never an observation of CountingEnv (0..4)
    obs(i, 1) = -1;
    act(i, 0) = 0;
  }
  SacTrainer trainer(env, eval_env, &rewards, o, 5);
  EXPECT_EQ(trainer.AddDemonstrations(obs, act, 3), 4);
  EXPECT_EQ(trainer.buffer().size(), 0);
  EXPECT_EQ(trainer.demonstrations().size(), 4);
  trainer.RunIteration();
  EXPECT_EQ(trainer.buffer().size(), 40);
  EXPECT_GT(trainer.sac().updates(), 0);
  ReplayBatch b;
  Rng rng(6);
  trainer.buffer().Sample(200, rng, &b);
  EXPECT_TRUE((b.obs.col(0).array() < 5).all()) << "a demonstration in the agent's buffer";
  trainer.demonstrations().Sample(50, rng, &b);
  EXPECT_TRUE((b.obs.col(0).array() >= 10).all());
  trainer.SaveCheckpoint(dir + "/checkpoint");
  SacTrainer back(env, eval_env, &rewards, o, 99);
  back.LoadCheckpoint(dir + "/checkpoint");
  EXPECT_EQ(back.demonstrations().size(), 4);
  EXPECT_EQ(back.buffer().size(), 40);
  // the resumed run draws the same mixed minibatches: same parameters after one more iteration
  trainer.RunIteration();
  back.RunIteration();
  EXPECT_EQ(back.sac().actor().net().params(), trainer.sac().actor().net().params());
  o.demo_share = 1.0;
  EXPECT_THROW(SacTrainer(env, eval_env, &rewards, o, 5), InputError);
}

TEST(SacTrainerTest, CheckpointRoundTripsTheLearnerAndTheBuffer) {
  const std::string dir = FreshDir("checkpoint");
  testing::PointMass env, eval_env;
  SacTrainerOptions o = SmallOptions();
  o.csv_path = dir + "/progress.csv";
  SacTrainer trainer(env, eval_env, nullptr, o, 4);
  trainer.RunIteration();
  trainer.SaveCheckpoint(dir + "/checkpoint");
  SacTrainer back(env, eval_env, nullptr, SmallOptions(), 99);
  back.LoadCheckpoint(dir + "/checkpoint");
  EXPECT_EQ(back.iteration(), 1);
  EXPECT_EQ(back.total_steps(), 500);
  EXPECT_EQ(back.buffer().size(), 500);
  EXPECT_EQ(back.sac().updates(), trainer.sac().updates());
  EXPECT_EQ(back.sac().actor().net().params(), trainer.sac().actor().net().params());
  EXPECT_EQ(back.Evaluate(3, 7), trainer.Evaluate(3, 7));
  // the log got one row with the on-policy log's leading columns
  const CsvTable log = ReadCsvTable(o.csv_path);
  ASSERT_EQ(log.rows.size(), 1u);
  EXPECT_EQ(log.Numbers("total_steps")[0], 500);
  // a damaged file is refused with its name
  fs::resize_file(dir + "/checkpoint", fs::file_size(dir + "/checkpoint") - 5);
  EXPECT_THROW(back.LoadCheckpoint(dir + "/checkpoint"), InputError);
}

TEST(SacTrainerTest, RejectsBadOptions) {
  testing::PointMass env, eval_env;
  SacTrainerOptions o = SmallOptions();
  o.steps_per_iteration = 510;  // not a multiple of the 50-step chunk
  EXPECT_THROW(SacTrainer(env, eval_env, nullptr, o, 1), InputError);
  o = SmallOptions();
  o.updates_per_step = 0;
  EXPECT_THROW(SacTrainer(env, eval_env, nullptr, o, 1), InputError);
}

}  // namespace
}  // namespace evb::rl
