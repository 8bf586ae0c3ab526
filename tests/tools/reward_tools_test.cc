#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>

#include "core/model.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "tools/client_commands.h"
#include "tools/commands.h"
#include "tools/fit_flags.h"
#include "tests/support/scratch_dir.h"

namespace evb::tools {
namespace {

using Runner = int (*)(int, const char* const*, std::ostream&, std::ostream&);

struct ToolRun {
  int code;
  std::string out, err;
};

ToolRun Call(Runner runner, std::vector<std::string> args) {
  args.insert(args.begin(), "tool");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  const int code = runner(static_cast<int>(argv.size()), argv.data(), out, err);
  return {code, out.str(), err.str()};
}

class RewardToolsTest : public ::testing::Test {
 protected:
  testing_support::ScratchDir scratch_{"reward_tools_test_"};
  void SetUp() override {
    dir_ = scratch_.path();
    const std::string data = EVB_DATA_DIR;
    obs_ = ReadNpy(data + "/Hopper-v2.observations.npy").topRows(1000);
    act_ = ReadNpy(data + "/Hopper-v2.actions.npy").topRows(1000);
    WriteNpy(Path("obs.npy"), obs_);
    WriteNpy(Path("act.npy"), act_);
  }
  std::string Path(const std::string& name) const { return dir_ + name; }
  std::vector<std::string> FitArgs(const std::string& model) const {
    return {"--estimator", "evb", "--obs", Path("obs.npy"), "--act", Path("act.npy"), "--traj-len", "250",
            "--out", model, "--quiet"};
  }
  std::string dir_;
  RowMatrix obs_, act_;
};

TEST_F(RewardToolsTest, FitThenScoreWritesOmegaAndReward) {
  const std::string model = Path("m.model");
  ToolRun fit = Call(RunRewardFit, FitArgs(model));
  ASSERT_EQ(fit.code, 0) << fit.err;
  EXPECT_NE(fit.out.find("tau"), std::string::npos);
  EXPECT_NE(fit.out.find("q10 / q50 / q90"), std::string::npos);
  ToolRun score = Call(RunRewardScore, {"--model", model, "--obs", Path("obs.npy"), "--act", Path("act.npy"), "--out",
                                    Path("r.npy"), "--quiet"});
  ASSERT_EQ(score.code, 0) << score.err;
  const RowMatrix r = ReadNpy(Path("r.npy"));
  ASSERT_EQ(r.rows(), 1000);
  ASSERT_EQ(r.cols(), 2);
  Vector omega, reward;
  LoadModel(model).Score(ConcatRows(obs_, act_), &omega, &reward);
  EXPECT_EQ(Vector(r.col(0)), omega);
  EXPECT_EQ(Vector(r.col(1)), reward);
}

TEST_F(RewardToolsTest, JsonSummaryCarriesTheFacts) {
  std::vector<std::string> args = FitArgs(Path("j.model"));
  args.push_back("--json");
  ToolRun fit = Call(RunRewardFit, args);
  ASSERT_EQ(fit.code, 0) << fit.err;
  for (const char* key : {"\"estimator\": \"evb\"", "\"rows\": 1000", "\"dims\": 14", "\"tau\": ", "\"fit_seconds\"",
                          "\"held_out_reward_quantiles_10_50_90\": ["})
    EXPECT_NE(fit.out.find(key), std::string::npos) << key << " missing in " << fit.out;
}

TEST_F(RewardToolsTest, FitRefusesBadInputWithAReason) {
  const auto expect_error = [&](std::vector<std::string> args, const std::string& needle) {
    const ToolRun r = Call(RunRewardFit, args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << "expected '" << needle << "' in: " << r.err;
  };
  std::vector<std::string> a = FitArgs(Path("x.model"));
  a[1] = "svm";
  expect_error(a, "unknown estimator 'svm'");
  a = FitArgs(Path("x.model"));
  a.insert(a.end(), {"--trees", "5"});
  expect_error(a, "--trees");
  a = FitArgs(Path("x.model"));
  a.insert(a.end(), {"--basis", "cubic"});
  expect_error(a, "--basis cubic");
  a = FitArgs(Path("x.model"));
  a[3] = Path("missing.npy");
  expect_error(a, "missing.npy: cannot open");
  RowMatrix bad = obs_;
  bad(17, 3) = INFINITY;
  WriteNpy(Path("bad.npy"), bad);
  a = FitArgs(Path("x.model"));
  a[3] = Path("bad.npy");
  expect_error(a, "row 17, column 3");
  WriteNpy(Path("short.npy"), RowMatrix(act_.topRows(999)));
  a = FitArgs(Path("x.model"));
  a[5] = Path("short.npy");
  expect_error(a, "rows");
  a = FitArgs(Path("x.model"));
  a[7] = "300";
  expect_error(a, "whole trajectories");
  a = FitArgs(Path("x.model"));
  a.insert(a.end(), {"--tau", "1", "--calibrate"});
  expect_error(a, "exclude");
  // nothing was written by any failed run
  EXPECT_FALSE(std::ifstream(Path("x.model")).good());
}

TEST_F(RewardToolsTest, ScoreRefusesBadInputWithAReason) {
  const std::string model = Path("s.model");
  ASSERT_EQ(Call(RunRewardFit, FitArgs(model)).code, 0);
  const auto expect_error = [&](const std::string& m, const std::string& o, const std::string& a,
                                const std::string& needle) {
    const ToolRun r = Call(RunRewardScore, {"--model", m, "--obs", o, "--act", a, "--out", Path("never.npy")});
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << "expected '" << needle << "' in: " << r.err;
  };
  RowMatrix nan_act = act_;
  nan_act(5, 2) = NAN;
  WriteNpy(Path("nan_act.npy"), nan_act);
  expect_error(model, Path("obs.npy"), Path("nan_act.npy"), "row 5, column 2");
  WriteNpy(Path("wide.npy"), RowMatrix::Zero(1000, 12));
  expect_error(model, Path("wide.npy"), Path("act.npy"), "obs_dim 11");
  WriteNpy(Path("few.npy"), RowMatrix(act_.topRows(10)));
  expect_error(model, Path("obs.npy"), Path("few.npy"), "rows");
  expect_error(Path("obs.npy"), Path("obs.npy"), Path("act.npy"), "not an EVB model file");
  const ToolRun unknown = Call(RunRewardScore, {"--model", model, "--bogus", "1"});
  EXPECT_EQ(unknown.code, 2);
  EXPECT_FALSE(std::ifstream(Path("never.npy")).good());
}

// the tau and estimator options reward_fit and imitate share, on an app of their own
int ParseFitOptions(std::vector<std::string> args, FitConfig* config, std::string* err_text) {
  CLI::App app("fit options", "fit");
  AddTauOptions(app, config);
  AllowEstimatorOptions(app);
  args.insert(args.begin(), "fit");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  const int code = cli::RunTool(app, static_cast<int>(argv.size()), argv.data(), out, err, [&] {
    config->options = EstimatorOptionsOf(app);
    return 0;
  });
  *err_text = err.str();
  return code;
}

TEST(RewardShardTest, PrintsEachKeysShardAndTheMovesBetweenTwoLayouts) {
  const ToolRun placed = Call(RunRewardShard, {"--shards", "u0,u1", "--keys", "hopper,walker,cheetah"});
  ASSERT_EQ(placed.code, 0) << placed.err;
  std::istringstream lines(placed.out);
  std::string key, url;
  size_t index = 0;
  int count = 0;
  while (lines >> key >> index >> url) {
    EXPECT_LT(index, 2u) << key;
    EXPECT_EQ(url, "u" + std::to_string(index)) << key;
    ++count;
  }
  EXPECT_EQ(count, 3);
  // two shards to three: only keys the new shard takes are listed, then the count
  std::string many;
  for (int k = 0; k < 300; ++k) {
    if (k > 0) many.push_back(',');
    many.append("m").append(std::to_string(k));
  }
  const ToolRun moved = Call(RunRewardShard, {"--shards", "u0,u1,u2", "--from-shards", "u0,u1", "--keys", many});
  ASSERT_EQ(moved.code, 0) << moved.err;
  std::istringstream rows(moved.out);
  std::string line;
  int moves = 0;
  std::string summary;
  while (std::getline(rows, line)) {
    if (line.find(" keys move ") != std::string::npos) {
      summary = line;
      continue;
    }
    std::istringstream f(line);
    size_t from = 0, to = 0;
    ASSERT_TRUE(f >> key >> from >> to >> url) << line;
    EXPECT_EQ(to, 2u) << line;
    EXPECT_EQ(url, "u2");
    EXPECT_LT(from, 2u);
    ++moves;
  }
  EXPECT_GT(moves, 60);  // about a third of 300
  EXPECT_LT(moves, 140);
  EXPECT_EQ(summary, std::to_string(moves) + " of 300 keys move (2 -> 3 shards)");
  EXPECT_EQ(Call(RunRewardShard, {"--shards", "u0", "--keys", "a,,b"}).code, 2);
}

TEST(FitFlagsTest, TauOptionsFillTheFitConfig) {
  std::string err;
  FitConfig fixed;
  ASSERT_EQ(ParseFitOptions({"--tau", "2.5", "--features", "64", "--whiten"}, &fixed, &err), 0) << err;
  EXPECT_EQ(fixed.tau_rule, TauRule::kFixed);
  EXPECT_EQ(fixed.tau, 2.5);
  EXPECT_EQ(fixed.options.values(), (std::map<std::string, std::string>{{"features", "64"}, {"whiten", ""}}));
  FitConfig calibrated;
  ASSERT_EQ(ParseFitOptions({"--calibrate", "--calibration-q", "0.8", "--calibration-r", "0.5"}, &calibrated, &err),
            0)
      << err;
  EXPECT_EQ(calibrated.tau_rule, TauRule::kCalibrate);
  EXPECT_EQ(calibrated.calibration_q, 0.8);
  EXPECT_EQ(calibrated.calibration_r, 0.5);
  FitConfig neither;
  ASSERT_EQ(ParseFitOptions({}, &neither, &err), 0) << err;
  EXPECT_EQ(neither.tau_rule, TauRule::kDefault);
  EXPECT_EQ(neither.calibration_q, FitConfig{}.calibration_q);
  FitConfig both;
  EXPECT_EQ(ParseFitOptions({"--calibrate", "--tau", "1"}, &both, &err), 2);
  EXPECT_NE(err.find("--tau and --calibrate exclude each other"), std::string::npos) << err;
  FitConfig negative;
  EXPECT_EQ(ParseFitOptions({"--tau", "-1"}, &negative, &err), 2);
  EXPECT_NE(err.find("--tau must be positive"), std::string::npos) << err;
}

}  // namespace
}  // namespace evb::tools
