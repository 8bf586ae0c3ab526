// imitate end to end (label: integration): the tool fits a model, starts its own reward_server on
// a quiet port, trains through a spawned rollout worker, and resumes after being killed outright.
// Skips, saying why, where host-only multicast is not available. The option checks run in
// process and need no network.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <thread>

#include "core/io/npy.h"
#include "core/model_file.h"
#include "learning/imitation/commands.h"
#include "learning/rl/csv_log.h"
#include "tests/support/process.h"
#include "tests/support/scratch_dir.h"

namespace evb::imitation {
namespace {

using testing_support::ChildProcess;
using namespace std::chrono_literals;

std::string Bin(const std::string& rel) { return std::string(EVB_BINARY_DIR) + "/" + rel; }
std::string Data(const std::string& file) { return std::string(EVB_DATA_DIR) + "/" + file; }
std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
bool Exists(const std::string& path) { return std::ifstream(path).good(); }

// a number from final.json ("key": value)
double JsonNumber(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::stod(json.substr(at + key.size() + 4));
}

int RunInProcess(std::vector<std::string> args, std::string* err_text, std::string* out_text = nullptr) {
  args.insert(args.begin(), "imitate");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  const int code = RunImitate(static_cast<int>(argv.size()), argv.data(), out, err);
  *err_text = err.str();
  if (out_text != nullptr) *out_text = out.str();
  return code;
}

class ImitateTest : public ::testing::Test {
 protected:
  testing_support::ScratchDir scratch_{"evb_imitate_"};
  void SetUp() override {
    dir_ = scratch_.path();
  }
  // the paper-linear model (fitted in milliseconds) on Hopper's bundled demonstrations
  static std::vector<std::string> HopperPaperLinear() {
    return {"--env",       "Hopper",
            "--estimator", "evb",
            "--basis",     "paper-linear",
            "--obs",       Data("Hopper-v2.observations.npy"),
            "--act",       Data("Hopper-v2.actions.npy")};
  }
  // a tiny run: the paper-linear model (fitted in milliseconds), 10 iterations of 200 steps
  std::vector<std::string> Args(const std::string& out) const {
    std::vector<std::string> args = HopperPaperLinear();
    args.insert(args.begin(), Bin("bin/imitate"));
    args.insert(args.end(), {"--env-steps", "2000", "--steps-per-iteration", "200", "--workers", "1",
                             "--checkpoint-every", "1", "--eval-episodes", "2", "--out", out});
    return args;
  }
  std::string dir_;
};

TEST_F(ImitateTest, RunsEndToEndThroughItsOwnServerAndResumesAfterAKill) {
  {
    lcm::LCM probe("udpm://239.255.76.67:30000?ttl=0");
    if (!probe.good())
      GTEST_SKIP() << "no UDP multicast here (lcm_create failed; needs a multicast route, e.g. ip route add "
                      "224.0.0.0/4 dev lo)";
  }
  const std::string out = dir_ + "run";
  {
    // killed outright once a few iterations are checkpointed
    ChildProcess first(Args(out), dir_ + "first.log");
    ASSERT_TRUE(first.started());
    const auto give_up = std::chrono::steady_clock::now() + 120s;
    while (rl::ReadCsvTable(out + "/progress.csv").rows.size() < 3 && first.running() &&
           std::chrono::steady_clock::now() < give_up)
      std::this_thread::sleep_for(20ms);
    ASSERT_TRUE(first.running()) << Read(first.log_path());
    first.Signal(SIGKILL);
    first.Wait(10s);
  }
  EXPECT_FALSE(Exists(out + "/final.json"));
  // its server got SIGTERM when imitate died, and drained
  for (int i = 0; i < 500 && Read(out + "/server.log").find("event=stop") == std::string::npos; ++i)
    std::this_thread::sleep_for(20ms);
  EXPECT_NE(Read(out + "/server.log").find("event=stop"), std::string::npos) << Read(out + "/server.log");

  ChildProcess second(Args(out), dir_ + "second.log");
  ASSERT_EQ(second.Wait(180s), 0) << Read(second.log_path());
  const std::string log = Read(second.log_path());
  EXPECT_NE(log.find("resuming " + out + " at iteration "), std::string::npos) << log;
  EXPECT_EQ(log.find("imitate: fitted"), std::string::npos) << "the model is fitted once\n" << log;

  // the log: iterations 1..10 once each, learned rewards in (0, 1], true returns recorded
  const rl::CsvTable csv = rl::ReadCsvTable(out + "/progress.csv");
  const std::vector<double> iterations = csv.Numbers("iteration");
  ASSERT_EQ(iterations.size(), 10u);
  for (size_t i = 0; i < iterations.size(); ++i) EXPECT_EQ(iterations[i], static_cast<double>(i + 1));
  for (double r : csv.Numbers("mean_learned_reward")) {
    EXPECT_GT(r, 0.0);
    EXPECT_LE(r, 1.0);
  }
  EXPECT_EQ(csv.Numbers("total_steps").back(), 2000.0);

  // the summary: the budget, the returns, the expert's return under the project's reward
  const std::string final_json = Read(out + "/final.json");
  EXPECT_EQ(JsonNumber(final_json, "env_steps"), 2000.0) << final_json;
  EXPECT_TRUE(std::isfinite(JsonNumber(final_json, "final_return"))) << final_json;
  EXPECT_TRUE(std::isfinite(JsonNumber(final_json, "eval_return"))) << final_json;
  EXPECT_NEAR(JsonNumber(final_json, "expert_return"), 3779.6, 1.0) << final_json;
  EXPECT_EQ(JsonNumber(final_json, "tau"), 1.0) << "paper-linear keeps tau = 1\n" << final_json;
  EXPECT_EQ(JsonNumber(final_json, "resumed"), 1.0) << final_json;
  EXPECT_GT(JsonNumber(final_json, "wall_seconds"), 0.0) << final_json;

  // a finished run is left alone; other settings in the same directory are refused
  ChildProcess third(Args(out), dir_ + "third.log");
  ASSERT_EQ(third.Wait(60s), 0) << Read(third.log_path());
  EXPECT_NE(Read(third.log_path()).find("is finished (final.json); nothing to do"), std::string::npos);
  std::vector<std::string> other = Args(out);
  other[6] = "rff";
  ChildProcess fourth(other, dir_ + "fourth.log");
  EXPECT_EQ(fourth.Wait(60s), 2) << Read(fourth.log_path());
  EXPECT_NE(Read(fourth.log_path()).find("holds a run with other settings"), std::string::npos)
      << Read(fourth.log_path());
}

TEST_F(ImitateTest, BadOptionsAreRefusedNamingTheProblem) {
  std::string err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--algo", "ddpg", "--out", dir_ + "a"}, &err), 2);
  EXPECT_NE(err.find("--algo must be trpo, ppo or sac, got 'ddpg'"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--algo", "sac", "--bc-epochs", "2", "--out", dir_ + "a"}, &err), 2);
  EXPECT_NE(err.find("--algo sac learns from scratch"), std::string::npos) << err;
  EXPECT_EQ(
      RunInProcess({"--env", "Hopper", "--estimator", "evb", "--bogus", "1", "--out", dir_ + "b"}, &err), 2);
  EXPECT_NE(err.find("bogus"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--method", "a/b", "--out", dir_ + "c"}, &err), 2);
  EXPECT_NE(err.find("--method must be a plain label"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--env-steps", "0", "--out", dir_ + "d"}, &err), 2);
  EXPECT_NE(err.find("--env-steps 0 (no RL) needs --bc-epochs E"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--env-steps", "-5", "--out", dir_ + "d2"}, &err), 2);
  EXPECT_NE(err.find("--env-steps must be >= 0"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--obs", dir_ + "missing.npy", "--out", dir_ + "e"}, &err), 2);
  EXPECT_NE(err.find("missing.npy"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--tau", "1", "--calibrate", "--out", dir_ + "f"}, &err), 2);
  EXPECT_NE(err.find("--tau and --calibrate exclude each other"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--demo-replay", "--out", dir_ + "g"}, &err), 2);
  EXPECT_NE(err.find("--demo-replay needs --algo sac"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--algo", "sac", "--reward-cap", "0", "--out", dir_ + "h"}, &err), 2);
  EXPECT_NE(err.find("--reward-cap must be in (0, 1], got 0"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--reward-cap", "0.5", "--out", dir_ + "i"}, &err), 2);
  EXPECT_NE(err.find("--reward-cap needs --algo sac"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--algo", "sac", "--log-reward-floor", "1", "--out", dir_ + "j"}, &err),
            2);
  EXPECT_NE(err.find("--log-reward-floor must be in [0, 1), got 1"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--log-reward-floor", "0.001", "--out", dir_ + "k"}, &err), 2);
  EXPECT_NE(err.find("--log-reward-floor needs --algo sac"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--algo", "sac", "--smooth-reward-weight", "-1", "--out", dir_ + "l"}, &err),
            2);
  EXPECT_NE(err.find("--smooth-reward-weight must be >= 0, got -1"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--smooth-reward-weight", "0.25", "--out", dir_ + "m"}, &err), 2);
  EXPECT_NE(err.find("--smooth-reward-weight needs --algo sac"), std::string::npos) << err;
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--algo", "sac", "--smooth-reward-power", "1", "--out", dir_ + "n"}, &err),
            2);
  EXPECT_NE(err.find("--smooth-reward-power must be in (0, 1), got 1"), std::string::npos) << err;
}

// --algo sac --demo-replay: the four demonstrations' transitions (1000-row trajectories, the last
// row of each without a successor) enter the buffer before the first step; the setting is part
// of the run's identity (run.txt)
TEST_F(ImitateTest, SacWithDemoReplayStartsWithTheDemonstrationsInItsBuffer) {
  std::vector<std::string> args{"imitate", "--env", "Hopper", "--estimator", "evb", "--basis", "paper-linear",
                                "--obs", Data("Hopper-v2.observations.npy"), "--act", Data("Hopper-v2.actions.npy"),
                                "--algo", "sac", "--demo-replay", "--env-steps", "1000", "--eval-episodes", "1",
                                "--out", dir_ + "sac"};
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  ASSERT_EQ(RunImitate(static_cast<int>(argv.size()), argv.data(), out, err), 0) << err.str();
  EXPECT_NE(out.str().find("demonstration replay: 3996 expert transitions in the replay buffer"), std::string::npos)
      << out.str();
  EXPECT_TRUE(Exists(dir_ + "sac/final.json"));
  EXPECT_NE(Read(dir_ + "sac/run.txt").find("demo_replay 1"), std::string::npos);
}

// --sac-reward server: the off-policy learner's rewards come through a reward_server the run
// starts, and they are the in-process model's bit for bit, so the two runs' logs agree in every
// column but the timings (the learner is deterministic for a seed)
TEST_F(ImitateTest, SacThroughItsOwnServerLearnsWhatItLearnsInProcess) {
  {
    lcm::LCM probe("udpm://239.255.76.67:30000?ttl=0");
    if (!probe.good()) GTEST_SKIP() << "no UDP multicast here (lcm_create failed; needs a multicast route)";
  }
  std::string err, out;
  std::vector<std::string> common = HopperPaperLinear();
  common.insert(common.end(),
                {"--algo", "sac", "--demo-replay", "--env-steps", "2000", "--eval-episodes", "1"});
  std::vector<std::string> in_process = common, served = common;
  in_process.insert(in_process.end(), {"--out", dir_ + "model"});
  served.insert(served.end(), {"--sac-reward", "server", "--server-bin", Bin("bin/reward_server"), "--out",
                               dir_ + "server"});
  ASSERT_EQ(RunInProcess(in_process, &err), 0) << err;
  ASSERT_EQ(RunInProcess(served, &err, &out), 0) << err;
  EXPECT_NE(out.find("imitate: starting reward_server on"), std::string::npos) << out;
  EXPECT_NE(out.find("reward_server imitate_evb"), std::string::npos) << out;  // the learner names its source
  // every column but the last three (seconds, steps/s, updates/s)
  auto without_timings = [](const std::string& csv) {
    std::istringstream in(csv);
    std::string line, kept;
    while (std::getline(in, line)) {
      for (int k = 0; k < 3; ++k) line = line.substr(0, line.rfind(','));
      kept += line + "\n";
    }
    return kept;
  };
  const std::string a = without_timings(Read(dir_ + "model/progress.csv"));
  ASSERT_NE(a.find("\n2,2000,"), std::string::npos) << a;  // both iterations logged
  EXPECT_EQ(without_timings(Read(dir_ + "server/progress.csv")), a);
  EXPECT_EQ(JsonNumber(Read(dir_ + "server/final.json"), "eval_return"),
            JsonNumber(Read(dir_ + "model/final.json"), "eval_return"));
  EXPECT_EQ(RunInProcess({"--env", "Hopper", "--sac-reward", "server", "--out", dir_ + "x"}, &err), 2);
  EXPECT_NE(err.find("--sac-reward needs --algo sac"), std::string::npos) << err;
}

// --executed-actions: the reward is fitted on the demonstrated actions clipped to the action
// bounds (the standardiser's action means are the clipped columns' means, not the raw ones), and
// the setting is part of the run's identity
TEST_F(ImitateTest, ExecutedActionsFitTheRewardOnTheClippedDemonstratedActions) {
  std::string err;
  const std::string out = dir_ + "exec";
  // (evb's rff default: paper-linear does not standardise its rows)
  ASSERT_EQ(RunInProcess({"--env", "Hopper", "--estimator", "evb", "--obs",
                          Data("Hopper-v2.observations.npy"), "--act", Data("Hopper-v2.actions.npy"), "--algo",
                          "sac", "--executed-actions", "--env-steps", "1000", "--eval-episodes", "1", "--out", out},
                         &err),
            0)
      << err;
  const RowMatrix act = ReadNpy(Data("Hopper-v2.actions.npy"));
  const Vector mean = LoadModel(out + "/model").standardizer().mean();
  ASSERT_EQ(mean.size(), 11 + act.cols());
  for (Eigen::Index j = 0; j < act.cols(); ++j) {
    const double clipped = act.col(j).cwiseMax(-1.0).cwiseMin(1.0).mean(), raw = act.col(j).mean();
    ASSERT_GT(std::abs(clipped - raw), 1e-3) << "column " << j << " would not tell the two apart";
    EXPECT_NEAR(mean[11 + j], clipped, 1e-12) << "column " << j;
  }
  EXPECT_NE(Read(out + "/run.txt").find("executed_actions 1"), std::string::npos);
  // the expert's return is still that of the actions as demonstrated (Hopper's 3779.6)
  EXPECT_NEAR(JsonNumber(Read(out + "/final.json"), "expert_return"), 3779.6, 1.0);
}

// --smooth-reward-weight and its power reach the off-policy learner (its settings line) and are
// part of the run's identity
TEST_F(ImitateTest, SmoothRewardReachesTheOffPolicyLearner) {
  std::string err, out;
  ASSERT_EQ(RunInProcess({"--env", "Hopper", "--estimator", "evb", "--basis", "paper-linear", "--obs",
                          Data("Hopper-v2.observations.npy"), "--act", Data("Hopper-v2.actions.npy"), "--algo", "sac",
                          "--smooth-reward-weight", "0.25", "--env-steps", "1000", "--eval-episodes", "1", "--out",
                          dir_ + "smooth"},
                         &err, &out),
            0)
      << err;
  EXPECT_NE(out.find("smooth reward weight 0.250000 power 0.152000"), std::string::npos) << out;
  EXPECT_NE(Read(dir_ + "smooth/run.txt").find("smooth_reward_weight 0.25 power 0.152\n"), std::string::npos);
}

// --log-reward-floor reaches the off-policy learner (its settings line names the floor and the
// absorbing reward log F) and is part of the run's identity
TEST_F(ImitateTest, LogRewardFloorReachesTheOffPolicyLearner) {
  std::vector<std::string> args{"imitate", "--env", "Hopper", "--estimator", "evb", "--basis", "paper-linear",
                                "--obs", Data("Hopper-v2.observations.npy"), "--act", Data("Hopper-v2.actions.npy"),
                                "--algo", "sac", "--log-reward-floor", "0.001", "--env-steps", "1000",
                                "--eval-episodes", "1", "--out", dir_ + "log"};
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  ASSERT_EQ(RunImitate(static_cast<int>(argv.size()), argv.data(), out, err), 0) << err.str();
  EXPECT_NE(out.str().find("absorbing reward -6.90776, log reward floored at 0.001000"), std::string::npos)
      << out.str();
  EXPECT_NE(Read(dir_ + "log/run.txt").find("log_reward_floor 0.001\n"), std::string::npos);
  // the same directory under another floor is another run: refused
  args[14] = "0.01";
  argv.clear();
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out2, err2;
  EXPECT_EQ(RunImitate(static_cast<int>(argv.size()), argv.data(), out2, err2), 2);
  EXPECT_NE(err2.str().find("holds a run with other settings"), std::string::npos) << err2.str();
}

TEST_F(ImitateTest, BehaviourCloningAloneIsEvaluatedWithoutAServer) {
  std::string err;
  const std::string out = dir_ + "bc";
  ASSERT_EQ(RunInProcess({"--env", "Hopper", "--method", "bc-only", "--obs",
                          Data("Hopper-v2.observations.npy"), "--act", Data("Hopper-v2.actions.npy"),
                          "--env-steps", "0", "--bc-epochs", "2", "--eval-episodes", "2", "--out", out},
                         &err),
            0)
      << err;
  const std::string final_json = Read(out + "/final.json");
  EXPECT_NE(final_json.find("\"learner\": \"bc\""), std::string::npos) << final_json;
  EXPECT_EQ(JsonNumber(final_json, "env_steps"), 0.0);
  EXPECT_GT(JsonNumber(final_json, "eval_return"), 0.0) << final_json;
  EXPECT_NEAR(JsonNumber(final_json, "expert_return"), 3779.6, 1.0);
  EXPECT_FALSE(Exists(out + "/progress.csv"));
  // deterministic: the same seed gives the same evaluation
  const std::string again = dir_ + "bc2";
  ASSERT_EQ(RunInProcess({"--env", "Hopper", "--method", "bc-only", "--obs",
                          Data("Hopper-v2.observations.npy"), "--act", Data("Hopper-v2.actions.npy"),
                          "--env-steps", "0", "--bc-epochs", "2", "--eval-episodes", "2", "--out", again},
                         &err),
            0);
  EXPECT_EQ(JsonNumber(Read(again + "/final.json"), "eval_return"), JsonNumber(final_json, "eval_return"));
}

}  // namespace
}  // namespace evb::imitation
