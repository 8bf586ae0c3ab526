#include "learning/rl/trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/check.h"
#include "learning/rl/ppo.h"
#include "learning/rl/trpo.h"
#include "tests/learning/rl/counting_env.h"
#include "tests/learning/rl/learner_fixtures.h"
#include "tests/learning/rl/test_util.h"

namespace evb::rl {
namespace {

namespace fs = std::filesystem;

// a fresh directory per test under the build tree
class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(EVB_BINARY_DIR) / "rl_trainer_test" /
           (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

std::unique_ptr<PolicyUpdater> SmallUpdater(const std::string& kind) {
  if (kind == "ppo") {
    PpoOptions o;
    o.steps_per_batch = 256;
    o.epochs = 2;
    return std::make_unique<PpoUpdater>(o);
  }
  TrpoOptions o;
  o.steps_per_batch = 256;
  return std::make_unique<TrpoUpdater>(o);
}

std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class CheckpointTest : public TrainerTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(CheckpointTest, ReloadGivesBitIdenticalActionsAndAResumeThatRepeats) {
  testing::PointMass env;
  Trainer a(env, testing::PointMassAgent(1), SmallUpdater(GetParam()), 11);
  a.Train(3, nullptr);
  const std::string ckpt = Path("run.ckpt");
  a.SaveCheckpoint(ckpt);

  // a trainer built from another seed takes everything from the checkpoint
  testing::PointMass env_b, env_c;
  Trainer b(env_b, testing::PointMassAgent(99), SmallUpdater(GetParam()), 12345);
  Trainer c(env_c, testing::PointMassAgent(98), SmallUpdater(GetParam()), 54321);
  b.LoadCheckpoint(ckpt);
  c.LoadCheckpoint(ckpt);
  EXPECT_EQ(b.iteration(), 3);
  EXPECT_EQ(b.total_steps(), 3 * 256);
  EXPECT_EQ(b.total_episodes(), a.total_episodes());
  EXPECT_TRUE(b.agent().policy == a.agent().policy);
  EXPECT_TRUE(b.agent().normalizer == a.agent().normalizer);
  EXPECT_TRUE(b.agent().value.net() == a.agent().value.net());
  const RowMatrix probe = testing::RandomRows(50, 2, 7, 2.0);
  for (Eigen::Index i = 0; i < probe.rows(); ++i)
    EXPECT_EQ(b.agent().MeanAction(probe.row(i).transpose()), a.agent().MeanAction(probe.row(i).transpose()));
  // sampled actions from the restored generator state agree too
  Rng ra(3), rb(3);
  EXPECT_EQ(b.agent().Act(probe.row(0).transpose(), rb), a.agent().Act(probe.row(0).transpose(), ra));

  // two resumed runs continue identically (generator and optimiser state restored)
  b.RunIteration();
  c.RunIteration();
  EXPECT_TRUE(b.agent().policy == c.agent().policy);
  EXPECT_TRUE(b.agent().value.net() == c.agent().value.net());
  EXPECT_FALSE(b.agent().policy == a.agent().policy);
  EXPECT_EQ(b.iteration(), 4);
}

INSTANTIATE_TEST_SUITE_P(Updaters, CheckpointTest, ::testing::Values("trpo", "ppo"));

TEST_F(TrainerTest, CorruptOrForeignCheckpointsAreRejectedNamingTheProblem) {
  testing::PointMass env;
  Trainer a(env, testing::PointMassAgent(1), SmallUpdater("trpo"), 1);
  a.RunIteration();
  const std::string ckpt = Path("a.ckpt");
  a.SaveCheckpoint(ckpt);
  const Vector params = a.agent().policy.params();

  // a flipped payload byte fails the checksum; the trainer keeps its state
  std::string bytes;
  {
    std::ifstream in(ckpt, std::ios::binary);
    std::ostringstream all;
    all << in.rdbuf();
    bytes = all.str();
  }
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  std::ofstream(Path("flipped.ckpt"), std::ios::binary) << flipped;
  Trainer b(env, testing::PointMassAgent(2), SmallUpdater("trpo"), 2);
  const Vector b_params = b.agent().policy.params();
  try {
    b.LoadCheckpoint(Path("flipped.ckpt"));
    FAIL() << "a corrupted checkpoint loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
  EXPECT_EQ(b.agent().policy.params(), b_params);
  // truncated
  std::ofstream(Path("short.ckpt"), std::ios::binary) << bytes.substr(0, bytes.size() - 9);
  EXPECT_THROW(b.LoadCheckpoint(Path("short.ckpt")), InputError);
  // another updater's checkpoint
  Trainer p(env, testing::PointMassAgent(1), SmallUpdater("ppo"), 1);
  try {
    p.LoadCheckpoint(ckpt);
    FAIL() << "a TRPO checkpoint loaded into a PPO trainer";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("trpo"), std::string::npos) << e.what();
  }
  EXPECT_THROW(b.LoadCheckpoint(Path("missing.ckpt")), InputError);
}

TEST_F(TrainerTest, TrainWritesProgressACsvRowPerIterationAndCheckpoints) {
  testing::PointMass env;
  TrainerOptions options;
  options.csv_path = Path("log.csv");
  options.checkpoint_path = Path("run.ckpt");
  options.checkpoint_every = 2;
  Trainer dut(env, testing::PointMassAgent(1), SmallUpdater("trpo"), 3, options);
  std::ostringstream progress;
  dut.Train(3, &progress);
  const std::string text = progress.str();
  EXPECT_NE(text.find("iter 1 "), std::string::npos) << text;
  EXPECT_NE(text.find("iter 3 "), std::string::npos) << text;
  EXPECT_NE(text.find("steps/s"), std::string::npos) << text;

  const std::vector<std::string> lines = Lines(options.csv_path);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0].substr(0, 22), "iteration,total_steps,");
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_EQ(std::count(lines[i].begin(), lines[i].end(), ','), 15) << lines[i];
    EXPECT_EQ(lines[i].substr(0, lines[i].find(',')), std::to_string(i));
  }
  // the end of Train checkpointed iteration 3 (not only iteration 2)
  Trainer resumed(env, testing::PointMassAgent(5), SmallUpdater("trpo"), 4, options);
  resumed.LoadCheckpoint(options.checkpoint_path);
  EXPECT_EQ(resumed.iteration(), 3);

  // a half line left by a crash is dropped when the log is reopened; rows continue after it
  { std::ofstream(options.csv_path, std::ios::app) << "4,1024,3"; }
  resumed.Train(4, nullptr);
  const std::vector<std::string> after = Lines(options.csv_path);
  ASSERT_EQ(after.size(), 5u);
  EXPECT_EQ(after[4].substr(0, after[4].find(',')), "4");
  EXPECT_EQ(std::count(after[4].begin(), after[4].end(), ','), 15);
}

TEST_F(TrainerTest, ARewardSourceReplacesTheLearnersRewardButNotTheTrueReturn) {
  testing::PointMass env;
  Trainer dut(env, testing::PointMassAgent(1), SmallUpdater("trpo"), 5);
  int calls = 0;
  CallbackRewardSource source("constant", [&calls](RowsRef obs, RowsRef act, Vector* r) {
    ++calls;
    EXPECT_EQ(act.cols(), 1);
    // the executed actions are within the bounds
    EXPECT_LE(act.cwiseAbs().maxCoeff(), 1.0);
    r->setConstant(obs.rows(), 0.25);
  });
  dut.set_reward_source(&source);
  const IterationStats s = dut.RunIteration();
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(s.mean_learned_reward, 0.25);
  EXPECT_NE(s.mean_true_reward, 0.25);
  EXPECT_GT(s.mean_true_reward, 0.0);
  EXPECT_GT(s.episodes, 0);
}

TEST(PrepareUpdateTest, BootstrapsTruncatedStepsFromTheirFinalObservationAndNotTerminatedOnes) {
  // episodes of 3 steps truncated, and of 2 steps terminated, each with a batch cut at the end
  for (int terminate_at : {0, 2}) {
    testing::CountingEnv env(3, terminate_at);
    RolloutCollector collector(env);
    const Agent agent = testing::CountingAgent(1);
    Rng rng(2);
    const RolloutBatch batch = collector.Collect(agent, 7, rng);
    const double gamma = 0.9;
    const UpdateBatch ub = PrepareUpdate(agent, batch, gamma, 0.8);
    EXPECT_EQ(ub.old_log_prob, agent.policy.LogProb(ub.z, batch.act));
    // one-step segment ends: return_t = r_t + gamma V(s_{t+1}) after truncation, r_t after termination
    const Vector final_values = agent.value.Predict(agent.normalizer.Apply(batch.final_obs));
    for (size_t k = 0; k < batch.final_steps.size(); ++k) {
      const Eigen::Index t = batch.final_steps[k];
      EXPECT_NEAR(ub.returns[t], batch.reward[t] + gamma * final_values[static_cast<Eigen::Index>(k)], 1e-12);
    }
    for (Eigen::Index t = 0; t < batch.steps(); ++t) {
      if (batch.ends[t] == StepEnd::kTerminated) {
        EXPECT_NEAR(ub.returns[t], batch.reward[t], 1e-12);
      }
    }
  }
}

TEST(ConcatenateBatchesTest, GaeOnJoinedBatchesEqualsGaeOnEachPart) {
  // two "workers" with their own environments and generators
  testing::CountingEnv env_a(3, 0), env_b(4, 2);
  RolloutCollector wa(env_a), wb(env_b);
  const Agent agent = testing::CountingAgent(1);
  Rng ra(1), rb(2);
  const RolloutBatch a = wa.Collect(agent, 5, ra);
  const RolloutBatch b = wb.Collect(agent, 6, rb);
  const RolloutBatch joined = ConcatenateBatches({a, b});
  ASSERT_EQ(joined.steps(), 11);
  EXPECT_EQ(joined.final_steps.size(), a.final_steps.size() + b.final_steps.size());
  EXPECT_EQ(joined.episode_returns.size(), a.episode_returns.size() + b.episode_returns.size());
  const UpdateBatch ua = PrepareUpdate(agent, a, 0.9, 0.8);
  const UpdateBatch ub = PrepareUpdate(agent, b, 0.9, 0.8);
  const UpdateBatch uj = PrepareUpdate(agent, joined, 0.9, 0.8);
  EXPECT_EQ(uj.advantages.head(5), ua.advantages);
  EXPECT_EQ(uj.advantages.tail(6), ub.advantages);
  EXPECT_EQ(uj.returns.tail(6), ub.returns);
}

TEST_F(TrainerTest, LearnsFromABatchCollectedElsewhere) {
  testing::PointMass env, worker_env;
  Trainer dut(env, testing::PointMassAgent(1), SmallUpdater("trpo"), 5);
  RolloutCollector worker(worker_env);
  Rng rng(6);
  const RolloutBatch part1 = worker.Collect(dut.agent(), 100, rng);
  const RolloutBatch part2 = worker.Collect(dut.agent(), 156, rng);
  const GaussianPolicy before = dut.agent().policy;
  const IterationStats s = dut.LearnFromBatch(ConcatenateBatches({part1, part2}), 0.5);
  EXPECT_EQ(s.total_steps, 256);
  EXPECT_EQ(dut.iteration(), 1);
  EXPECT_GE(s.seconds, 0.5);
  EXPECT_FALSE(dut.agent().policy == before);
  // a batch whose parts disagree is refused
  RolloutBatch no_finals = part1;
  no_finals.final_obs.resize(0, 2);
  EXPECT_THROW(dut.LearnFromBatch(no_finals), InputError);
  RolloutBatch wide = part1;
  wide.obs.conservativeResize(Eigen::NoChange, 3);
  EXPECT_THROW(dut.LearnFromBatch(wide), InputError);
  EXPECT_EQ(dut.iteration(), 1);
}

TEST_F(TrainerTest, RejectsAnAgentThatDoesNotFitTheEnvironment) {
  testing::PointMass env;
  PolicyOptions po;
  po.hidden = {4};
  EXPECT_THROW(Trainer(env, Agent::Make(3, 1, po, ValueOptions{}, 1), SmallUpdater("trpo"), 1), InputError);
  EXPECT_THROW(Trainer(env, testing::PointMassAgent(1), nullptr, 1), InputError);
}

}  // namespace
}  // namespace evb::rl
