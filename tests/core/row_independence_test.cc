// A row's score must not depend on which other rows share its batch: the server coalesces
// requests into batches of any composition, and reward_client must return exactly what
// reward_score does. Checked bit for bit for every estimator, in each precision it has.
#include <gtest/gtest.h>

#include <random>

#include "core/fit.h"
#include "tests/support/expert_data.h"

namespace evb {
namespace {

struct Case {
  const char* kind;
  std::vector<std::pair<const char*, const char*>> options;
  const char* env = "Hopper";
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.kind << " on " << c.env;
  for (const auto& [k, v] : c.options) *os << " --" << k << " " << v;
}

class RowIndependenceTest : public ::testing::TestWithParam<Case> {};

TEST_P(RowIndependenceTest, ScoresAreBitIdenticalForAnySplit) {
  const auto e = testing_support::LoadExpert(GetParam().env, 1000);
  EstimatorOptions options;
  for (const auto& [k, v] : GetParam().options) options.Set(k, v);
  const RowMatrix rows = ConcatRows(e.obs, e.act);
  const RewardModel model =
      FitSupportOnly(rows.topRows(600), static_cast<int>(e.obs.cols()), GetParam().kind, options, 7);
  // score rows far from and near the expert: held-out rows with some actions perturbed
  RowMatrix query = rows.bottomRows(400);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (Eigen::Index i = 0; i < query.rows(); i += 3)
    for (Eigen::Index j = e.obs.cols(); j < query.cols(); ++j) query(i, j) += noise(rng);

  Vector all_omega, all_reward;
  model.Score(query, &all_omega, &all_reward);
  for (const Eigen::Index chunk : {Eigen::Index{1}, Eigen::Index{7}, Eigen::Index{64}, Eigen::Index{333}}) {
    // single rows: every third one (each costs a padded block), still every block position mod 3
    const Eigen::Index stride = chunk == 1 ? 3 : chunk;
    for (Eigen::Index begin = 0; begin < query.rows(); begin += stride) {
      const Eigen::Index len = std::min(chunk, query.rows() - begin);
      Vector omega, reward;
      model.Score(query.middleRows(begin, len), &omega, &reward);
      for (Eigen::Index i = 0; i < len; ++i) {
        ASSERT_EQ(omega[i], all_omega[begin + i])
            << GetParam().kind << " chunk " << chunk << " row " << begin + i;
        ASSERT_EQ(reward[i], all_reward[begin + i])
            << GetParam().kind << " chunk " << chunk << " row " << begin + i;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllEstimators, RowIndependenceTest,
    ::testing::Values(Case{"evb", {{"features", "64"}}}, Case{"evb", {}},
                      Case{"evb", {{"basis", "paper-linear"}}}, Case{"evb", {{"basis", "poly2"}}},
                      Case{"evb", {{"features", "512"}}}, Case{"ij", {{"trees", "20"}}}, Case{"ij", {}},
                      Case{"ntk", {}}, Case{"ntk", {{"inducing", "100"}}}, Case{"kde", {}},
                      Case{"red", {{"epochs", "2"}}}, Case{"evb", {{"features", "64"}}, "HalfCheetah"},
                      Case{"ij", {{"trees", "20"}}, "Walker2d"},
                      // evb, red and ntk score in float32 by default; their float64 kernels too
                      Case{"evb", {{"precision", "float64"}}},
                      Case{"evb", {{"features", "512"}, {"precision", "float64"}}},
                      Case{"evb", {{"basis", "paper-linear"}, {"precision", "float64"}}},
                      Case{"kde", {{"precision", "float32"}}},
                      Case{"red", {{"epochs", "2"}, {"precision", "float64"}}},
                      // ntk too since 2026-12-24
                      Case{"ntk", {{"precision", "float64"}}},
                      Case{"ntk", {{"inducing", "100"}, {"precision", "float64"}}}),
    [](const ::testing::TestParamInfo<Case>& p) {
      return std::string(p.param.kind) + std::to_string(p.index);
    });

}  // namespace
}  // namespace evb
