#include "learning/learner/off_policy_run.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>
#include <string>

#include "core/base/check.h"
#include "learning/rl/csv_log.h"

namespace evb::learner {
namespace {

namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) {
  const fs::path dir = fs::path(EVB_BINARY_DIR) / "off_policy_run_test" / name;
  fs::remove_all(dir);
  return dir.string();
}

// a small, fast configuration on the real Hopper: 1000-step iterations, a checkpoint after each
OffPolicyRunConfig Small(const std::string& dir, int64_t steps) {
  OffPolicyRunConfig c;
  c.env = "Hopper";
  c.dir = dir;
  c.seed = 3;
  c.env_steps = steps;
  c.trainer.sac.hidden = {8};
  c.trainer.sac.batch_size = 16;
  c.trainer.random_steps = 500;
  c.trainer.update_after = 100;
  c.trainer.eval_every = 0;
  c.checkpoint_every = 1;
  c.eval_episodes = 1;
  return c;
}

TEST(OffPolicyRunTest, ResumesFromTheCheckpointAndFinishesWithThePolicy) {
  const std::string dir = FreshDir("resume");
  std::ostringstream log;
  // first session: 2 of 3 iterations (as if stopped there), the checkpoint kept for the resume
  OffPolicyRunConfig first = Small(dir, 2000);
  first.drop_finished_checkpoint = false;
  const LearnerRunResult a = RunOffPolicy(first, nullptr, log);
  EXPECT_EQ(a.steps, 2000);
  EXPECT_TRUE(fs::exists(dir + "/checkpoint"));
  // a second call without resume refuses the directory
  EXPECT_THROW(RunOffPolicy(Small(dir, 3000), nullptr, log), InputError);
  OffPolicyRunConfig second = Small(dir, 3000);
  second.resume = true;
  const LearnerRunResult b = RunOffPolicy(second, nullptr, log);
  EXPECT_TRUE(b.resumed);
  EXPECT_EQ(b.start_iteration, 2);
  EXPECT_EQ(b.iterations, 3);
  EXPECT_EQ(b.steps, 3000);
  // one log row per iteration, none twice; the finished run keeps its policy, not the checkpoint
  const rl::CsvTable t = rl::ReadCsvTable(dir + "/progress.csv");
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.Numbers("total_steps")[2], 3000);
  EXPECT_TRUE(fs::exists(dir + "/policy"));
  EXPECT_FALSE(fs::exists(dir + "/checkpoint"));
  EXPECT_EQ(b.eval_returns.size(), 1u);
  // a finished run is not started again from zero
  EXPECT_THROW(RunOffPolicy(second, nullptr, log), InputError);
}

TEST(OffPolicyRunTest, RejectsBadSettings) {
  std::ostringstream log;
  OffPolicyRunConfig c = Small(FreshDir("bad"), 0);
  EXPECT_THROW(RunOffPolicy(c, nullptr, log), InputError);
  c = Small("", 1000);
  EXPECT_THROW(RunOffPolicy(c, nullptr, log), InputError);
}

}  // namespace
}  // namespace evb::learner
