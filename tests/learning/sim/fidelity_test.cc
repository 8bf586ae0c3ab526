// The models against the recorded expert dynamics: every usable bundled row replayed one step.
#include "learning/sim/fidelity.h"

#include <gtest/gtest.h>

#include <sstream>

#include "core/base/check.h"
#include "core/io/npy.h"
#include "learning/sim/fidelity_tool.h"

namespace evb::sim {
namespace {

FidelityReport Measure(const std::string& env) {
  const std::string dir = EVB_DATA_DIR;
  return MeasureFidelity(env, ReadNpy(dir + "/" + env + "-v2.observations.npy"),
                         ReadNpy(dir + "/" + env + "-v2.actions.npy"), 1000);
}

// Thresholds. The replay is deterministic: the measured figures (docs/environments.md, from
// scripts/env_fidelity.sh) move only with rounding (compiler, CPU, libm: ~1e-12 std units), so
// the limits need no statistical margin. They are 2x the measured pooled median and 2x the
// measured largest per-dimension median, and 1.5x the measured pooled mean (the mean is the
// statistic most sensitive to contact changes, which touch few rows). docs/environments.md
// ("What the check detects", the same replay on edited model files) shows what they catch:
// e.g. Hopper gears 200 -> 190 (median 6x), armature 1 -> 0.9 (9x), Euler instead of RK4
// (median 6.7x), foot friction 2.0 -> 1.9 (mean 1.8x); Walker2d gears 100 -> 95 (mean 1.7x),
// both feet friction 1.9 as in v5 (per-dim median 2.1x); HalfCheetah bthigh stiffness 240 ->
// 230 (per-dim median 2.9x), MuJoCo's default solimp (mean 2.9x). Small contact-only changes
// (Hopper margin 0.001 -> 0, HalfCheetah friction 0.4 -> 0.5) pass: tests/sim/model_test.cc
// pins those values.
struct Expected {
  const char* env;
  double pooled_median, worst_dim_median, pooled_mean;  // measured
  int replayed;
  double gym_return;  // data/README.md's estimate of the demonstrations' return
};

class Fidelity : public ::testing::TestWithParam<Expected> {};

TEST_P(Fidelity, OneStepErrorAndReturnsMatchTheRecordedDynamics) {
  const Expected& e = GetParam();
  const FidelityReport r = Measure(e.env);
  EXPECT_EQ(r.rows, 4000);
  EXPECT_EQ(r.trajectories, 4);
  EXPECT_EQ(r.replayed, e.replayed);
  EXPECT_EQ(r.replayed + r.skipped_end + r.skipped_clipped, r.rows);
  EXPECT_EQ(r.skipped_end, 4);
  EXPECT_EQ(r.unhealthy, 0);  // the experts never fall
  EXPECT_LT(r.pooled_median, 2.0 * e.pooled_median) << e.env;
  EXPECT_LT(r.median[r.worst_dim], 2.0 * e.worst_dim_median) << e.env;
  EXPECT_LT(r.pooled_mean, 1.5 * e.pooled_mean) << e.env;
  // and not suspiciously better than measured (e.g. comparing a row with itself)
  EXPECT_GT(r.pooled_median, 0.5 * e.pooled_median) << e.env;
  ASSERT_EQ(r.returns.size(), 4u);
  double mean = 0;
  for (double R : r.returns) mean += R / 4;
  EXPECT_NEAR(mean, e.gym_return, 0.01 * e.gym_return) << e.env;
  for (size_t k = 0; k < 4; ++k) EXPECT_NEAR(r.returns[k], r.returns_from_velocity[k], 0.01 * e.gym_return);
  EXPECT_LT(r.seconds, 5.0);
}

INSTANTIATE_TEST_SUITE_P(Envs, Fidelity,
                         ::testing::Values(Expected{"Hopper", 9.11e-5, 1.59e-3, 8.1e-4, 3199, 3780},
                                           Expected{"Walker2d", 1.82e-3, 9.13e-3, 6.7e-3, 404, 5530},
                                           Expected{"HalfCheetah", 5.24e-3, 8.92e-3, 7.4e-3, 3996, 4150}),
                         [](const auto& param_info) { return std::string(param_info.param.env); });

TEST(SimFidelity, QuantileIsNumpysLinearInterpolation) {
  std::vector<double> v = {4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.9), 3.7);
  EXPECT_DOUBLE_EQ(Quantile(v, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.0), 1.0);
}

TEST(SimFidelity, BadInputsAreNamed) {
  RowMatrix obs = RowMatrix::Zero(10, 11), act = RowMatrix::Zero(10, 3);
  EXPECT_THROW(MeasureFidelity("Hopper", obs, act, 3), InputError);                      // not whole
  EXPECT_THROW(MeasureFidelity("Hopper", obs, RowMatrix::Zero(10, 6), 5), InputError);   // width
  EXPECT_THROW(MeasureFidelity("Hopper", RowMatrix::Zero(10, 17), act, 5), InputError);  // width
  EXPECT_THROW(MeasureFidelity("Ant", obs, act, 5), InputError);
}

int RunTool(std::vector<std::string> args, std::string* out, std::string* err) {
  std::vector<const char*> argv = {"sim_fidelity"};
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream o, e;
  const int code = RunSimFidelity(static_cast<int>(argv.size()), argv.data(), o, e);
  *out = o.str();
  *err = e.str();
  return code;
}

TEST(SimFidelity, ToolReportsJsonAndFailsClearly) {
  std::string out, err;
  ASSERT_EQ(RunTool({"--env", "HalfCheetah", "--data", EVB_DATA_DIR, "--json"}, &out, &err), 0) << err;
  EXPECT_NE(out.find("\"env\": \"HalfCheetah\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"replayed\": 3996"), std::string::npos) << out;
  EXPECT_EQ(RunTool({"--env", "Ant", "--data", EVB_DATA_DIR}, &out, &err), 2);
  EXPECT_NE(err.find("Hopper, Walker2d, HalfCheetah"), std::string::npos) << err;
  EXPECT_EQ(RunTool({"--env", "Hopper", "--data", "/nonexistent"}, &out, &err), 2);
  EXPECT_EQ(RunTool({"--env", "Hopper", "--frobnicate"}, &out, &err), 2);
  EXPECT_EQ(RunTool({"--env", "Hopper", "--data", EVB_DATA_DIR, "--model",
                     std::string(EVB_SIM_MODEL_DIR) + "/walker2d.xml"},
                    &out, &err),
            2);
  EXPECT_NE(err.find("expected 6"), std::string::npos) << err;
  ASSERT_EQ(RunTool({"--env", "Hopper", "--bench", "200", "--threads", "2", "--json"}, &out, &err), 0) << err;
  EXPECT_NE(out.find("\"steps\": 400"), std::string::npos) << out;
}

}  // namespace
}  // namespace evb::sim
