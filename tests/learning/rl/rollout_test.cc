#include "learning/rl/rollout.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "core/base/check.h"
#include "tests/learning/rl/counting_env.h"
#include "tests/learning/rl/learner_fixtures.h"

namespace evb::rl {
namespace {

using testing::CountingAgent;
using testing::CountingEnv;

TEST(RolloutCollectorTest, TruncatedEpisodesAndTheBatchCutAreBootstrappedFromTheStepsObservation) {
  CountingEnv env(/*max_steps=*/3, /*terminate_at=*/0);
  RolloutCollector dut(env);
  const Agent agent = CountingAgent(1);
  Rng rng(2);
  const RolloutBatch b = dut.Collect(agent, 7, rng);
  // episodes of 3 steps: truncated at steps 2 and 5, the batch cut at step 6 (one step into the third)
  const std::vector<StepEnd> ends = {StepEnd::kNone, StepEnd::kNone,      StepEnd::kTruncated, StepEnd::kNone,
                                     StepEnd::kNone, StepEnd::kTruncated, StepEnd::kTruncated};
  EXPECT_EQ(b.ends, ends);
  EXPECT_EQ(b.truncated, (std::vector<uint8_t>{0, 0, 1, 0, 0, 1, 0}));
  EXPECT_EQ(b.terminated, std::vector<uint8_t>(7, 0));
  EXPECT_EQ(b.final_steps, (std::vector<Eigen::Index>{2, 5, 6}));
  // the final observations are what Step returned (k = 3, 3, 1), not the next reset's (k = 0)
  EXPECT_EQ(b.final_obs.col(0), Eigen::Vector3d(3, 3, 1));
  EXPECT_EQ(b.obs.col(0).transpose(), (Eigen::RowVectorXd(7) << 0, 1, 2, 0, 1, 2, 0).finished());
  EXPECT_EQ(b.true_reward.transpose(), (Eigen::RowVectorXd(7) << 1, 2, 3, 1, 2, 3, 1).finished());
  EXPECT_EQ(b.reward, b.true_reward);
  // two finished episodes of true return 1 + 2 + 3
  EXPECT_EQ(b.episode_returns, (std::vector<double>{6.0, 6.0}));
  EXPECT_EQ(b.episode_lengths, (std::vector<int>{3, 3}));
  // the cut episode continues in the next batch, and its length counts both parts
  const RolloutBatch next = dut.Collect(agent, 2, rng);
  EXPECT_EQ(next.obs(0, 0), 1.0);
  EXPECT_EQ(next.obs(0, 1), b.obs(6, 1));
  EXPECT_EQ(next.episode_returns, (std::vector<double>{6.0}));
  EXPECT_EQ(next.episode_lengths, (std::vector<int>{3}));
  EXPECT_EQ(env.resets(), 3);
}

TEST(RolloutCollectorTest, TerminatedEpisodesHaveNoBootstrapObservation) {
  CountingEnv env(/*max_steps=*/10, /*terminate_at=*/2);
  RolloutCollector dut(env);
  Rng rng(3);
  const RolloutBatch b = dut.Collect(CountingAgent(1), 4, rng);
  const std::vector<StepEnd> ends = {StepEnd::kNone, StepEnd::kTerminated, StepEnd::kNone,
                                     StepEnd::kTerminated};
  EXPECT_EQ(b.ends, ends);
  EXPECT_TRUE(b.final_steps.empty());
  EXPECT_EQ(b.final_obs.rows(), 0);
  EXPECT_EQ(b.episode_returns, (std::vector<double>{3.0, 3.0}));
}

TEST(RolloutCollectorTest, RecordsSampledAndClippedActionsAndRepeatsWithTheSeed) {
  CountingEnv env(5, 0);
  const Agent agent = CountingAgent(4);
  RolloutCollector a(env);
  Rng rng_a(5);
  const RolloutBatch ba = a.Collect(agent, 50, rng_a);
  EXPECT_GT((ba.act.array().abs() > 0.5).count(), 0);
  EXPECT_EQ(ba.env_act, ba.act.cwiseMax(-0.5).cwiseMin(0.5));
  // the actions are the policy's: log-probabilities finite, samples reproduce with the generator
  CountingEnv env_b(5, 0);
  RolloutCollector b(env_b);
  Rng rng_b(5);
  const RolloutBatch bb = b.Collect(agent, 50, rng_b);
  EXPECT_EQ(ba.act, bb.act);
  EXPECT_EQ(ba.obs, bb.obs);
  // deterministic collection uses the mean action
  Rng rng_c(6);
  const RolloutBatch mean = b.Collect(agent, 3, rng_c, /*deterministic=*/true);
  EXPECT_EQ(mean.act.row(0), agent.MeanAction(mean.obs.row(0).transpose()).transpose());
}

TEST(RolloutCollectorTest, AnEnvironmentErrorAbandonsTheEpisodeAndTheNextBatchResets) {
  CountingEnv env(10, 0);
  RolloutCollector dut(env);
  const Agent agent = CountingAgent(1);
  Rng rng(7);
  env.FailOnceAt(3);
  EXPECT_THROW(dut.Collect(agent, 5, rng), std::runtime_error);
  EXPECT_EQ(env.resets(), 1);
  const RolloutBatch b = dut.Collect(agent, 2, rng);
  EXPECT_EQ(env.resets(), 2);
  EXPECT_EQ(b.obs(0, 0), 0.0);
}

TEST(RolloutCollectorTest, RejectsAnAgentOfTheWrongShape) {
  CountingEnv env(5, 0);
  RolloutCollector dut(env);
  Rng rng(1);
  PolicyOptions po;
  po.hidden = {4};
  const Agent wrong = Agent::Make(3, 1, po, ValueOptions{}, 1);
  EXPECT_THROW(dut.Collect(wrong, 5, rng), InputError);
}

TEST(CallbackRewardSourceTest, ChecksTheCallbacksRewards) {
  CallbackRewardSource short_source("short",
                                    [](RowsRef obs, RowsRef, Vector* r) { r->setZero(obs.rows() - 1); });
  RowMatrix obs = RowMatrix::Zero(3, 2), act = RowMatrix::Zero(3, 1);
  Vector rewards;
  EXPECT_THROW(short_source.Rewards(obs, act, &rewards), InputError);
  CallbackRewardSource ok("ok", [](RowsRef o, RowsRef a, Vector* r) { *r = o.col(0) + a.col(0); });
  obs(1, 0) = 2.0;
  act(1, 0) = 0.5;
  ok.Rewards(obs, act, &rewards);
  EXPECT_EQ(rewards, Eigen::Vector3d(0, 2.5, 0));
}

TEST(EvaluateReturnsTest, RunsFullDeterministicEpisodes) {
  testing::PointMass env(20);
  const Agent agent = testing::PointMassAgent(2);
  const std::vector<double> r = EvaluateReturns(env, agent, 3, 10);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r, EvaluateReturns(env, agent, 3, 10));
  for (double x : r) EXPECT_GT(x, 0.0);
}

}  // namespace
}  // namespace evb::rl
