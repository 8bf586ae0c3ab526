// Held-out expert rows must score a higher reward than the same states with shuffled or random
// actions, on the bundled Hopper demonstrations, for every estimator (fast settings).
#include "core/separation.h"

#include <ostream>

#include <gtest/gtest.h>

#include "core/registry.h"
#include "core/io/npy.h"

namespace evb {
namespace {

struct Case {
  friend void PrintTo(const Case& c, std::ostream* os) { *os << c.estimator; }
  std::string estimator;
  EstimatorOptions options;
  double min_auc_shuffled;  // measured with these settings, less a margin (docs/estimators.md)
  double min_auc_random;
};

class SeparationTest : public ::testing::TestWithParam<Case> {};

TEST_P(SeparationTest, HeldOutExpertBeatsShuffledAndRandomActions) {
  const Case& c = GetParam();
  const std::string dir = EVB_DATA_DIR;
  const RowMatrix obs = ReadNpy(dir + "/Hopper-v2.observations.npy");
  const RowMatrix act = ReadNpy(dir + "/Hopper-v2.actions.npy");
  SeparationConfig config;
  config.estimator = c.estimator;
  config.options = c.options;
  config.traj_len = 1000;
  config.held_out = {3};
  config.throughput_rows = 0;
  config.seed = 1;
  const SeparationResult r = MeasureSeparation(obs, act, config);
  EXPECT_GE(r.auc_shuffled, c.min_auc_shuffled);
  EXPECT_GE(r.auc_random, c.min_auc_random);
}

INSTANTIATE_TEST_SUITE_P(
    Hopper, SeparationTest,
    ::testing::Values(Case{"evb", {{"basis", "rff"}, {"features", "256"}}, 0.95, 0.95},
                      Case{"evb", {{"basis", "poly2"}}, 0.95, 0.95},
                      Case{"evb", {{"basis", "linear"}}, 0.85, 0.85},
                      // ij's draw varies most: over held-out trajectories 0-3 x seeds 1-4 its AUCs
                      // were 0.874-0.963 (shuffled) and 0.936-0.988 (random)
                      Case{"ij", {{"trees", "100"}}, 0.85, 0.93},
                      Case{"kde", {}, 0.95, 0.99},
                      Case{"ntk", {}, 0.95, 0.99},
                      Case{"ntk", {{"inducing", "300"}}, 0.95, 0.99},
                      Case{"red", {{"epochs", "20"}}, 0.93, 0.98}),
    [](const ::testing::TestParamInfo<Case>& param_info) {
      std::string name = param_info.param.estimator + "_" + std::to_string(param_info.index);
      return name;
    });

}  // namespace
}  // namespace evb
