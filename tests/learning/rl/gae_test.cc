#include "learning/rl/gae.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/base/check.h"

namespace evb::rl {
namespace {

constexpr double kTol = 1e-12;

// three steps, rewards 1, values 0.5 0.4 0.3, gamma 0.9, lambda 0.8 (gamma lambda = 0.72)
const Vector kRewards = Vector::Ones(3);
const Vector kValues = (Vector(3) << 0.5, 0.4, 0.3).finished();

TEST(GaeTest, TerminatedEpisodeIsNotBootstrapped) {
  const Vector bootstrap = Vector::Constant(3, 99.0);  // must be ignored
  const GaeResult r = ComputeGae(kRewards, kValues, bootstrap,
                                 {StepEnd::kNone, StepEnd::kNone, StepEnd::kTerminated}, 0.9, 0.8);
  // delta_2 = 1 - 0.3 = 0.7; delta_1 = 1 + 0.9 * 0.3 - 0.4 = 0.87; delta_0 = 1 + 0.9 * 0.4 - 0.5 = 0.86
  // A_2 = 0.7; A_1 = 0.87 + 0.72 * 0.7 = 1.374; A_0 = 0.86 + 0.72 * 1.374 = 1.84928
  EXPECT_NEAR(r.advantages[2], 0.7, kTol);
  EXPECT_NEAR(r.advantages[1], 1.374, kTol);
  EXPECT_NEAR(r.advantages[0], 1.84928, kTol);
  EXPECT_NEAR(r.returns[0], 1.84928 + 0.5, kTol);
}

TEST(GaeTest, TruncatedEpisodeBootstrapsFromTheFinalObservationsValue) {
  Vector bootstrap = Vector::Zero(3);
  bootstrap[2] = 2.0;  // V(s_3)
  const GaeResult r = ComputeGae(kRewards, kValues, bootstrap,
                                 {StepEnd::kNone, StepEnd::kNone, StepEnd::kTruncated}, 0.9, 0.8);
  // delta_2 = 1 + 0.9 * 2 - 0.3 = 2.5; A_1 = 0.87 + 0.72 * 2.5 = 2.67; A_0 = 0.86 + 0.72 * 2.67 = 2.7824
  EXPECT_NEAR(r.advantages[2], 2.5, kTol);
  EXPECT_NEAR(r.advantages[1], 2.67, kTol);
  EXPECT_NEAR(r.advantages[0], 2.7824, kTol);
  EXPECT_NEAR(r.returns[2], 2.8, kTol);
}

TEST(GaeTest, EpisodesInOneBatchDoNotLeakIntoEachOther) {
  // episode A: steps 0-1, terminated; episode B: steps 2-3, cut by the batch end with V(s_4) = 1
  const Vector rewards = (Vector(4) << 1.0, 2.0, 3.0, 4.0).finished();
  const Vector values = (Vector(4) << 0.1, 0.2, 0.3, 0.4).finished();
  Vector bootstrap = Vector::Zero(4);
  bootstrap[3] = 1.0;
  const std::vector<StepEnd> ends = {StepEnd::kNone, StepEnd::kTerminated, StepEnd::kNone,
                                     StepEnd::kTruncated};
  const GaeResult r = ComputeGae(rewards, values, bootstrap, ends, 0.5, 1.0);
  // B: delta_3 = 4 + 0.5 - 0.4 = 4.1; delta_2 = 3 + 0.5 * 0.4 - 0.3 = 2.9; A_2 = 2.9 + 0.5 * 4.1 = 4.95
  // A: delta_1 = 2 - 0.2 = 1.8; delta_0 = 1 + 0.5 * 0.2 - 0.1 = 1.0; A_0 = 1.0 + 0.5 * 1.8 = 1.9
  EXPECT_NEAR(r.advantages[3], 4.1, kTol);
  EXPECT_NEAR(r.advantages[2], 4.95, kTol);
  EXPECT_NEAR(r.advantages[1], 1.8, kTol);
  EXPECT_NEAR(r.advantages[0], 1.9, kTol);
}

TEST(GaeTest, LambdaOneGivesDiscountedReturnsToGo) {
  // with lambda = 1 and a terminated episode, returns are the Monte Carlo discounted sums
  const Vector rewards = (Vector(3) << 1.0, 2.0, 4.0).finished();
  const Vector values = (Vector(3) << 7.0, -3.0, 0.5).finished();
  const GaeResult r = ComputeGae(rewards, values, Vector::Zero(3),
                                 {StepEnd::kNone, StepEnd::kNone, StepEnd::kTerminated}, 0.5, 1.0);
  EXPECT_NEAR(r.returns[0], 1.0 + 0.5 * 2.0 + 0.25 * 4.0, kTol);
  EXPECT_NEAR(r.returns[1], 2.0 + 0.5 * 4.0, kTol);
  EXPECT_NEAR(r.returns[2], 4.0, kTol);
}

TEST(GaeTest, RejectsAContinuingLastStepAndBadArguments) {
  const std::vector<StepEnd> open = {StepEnd::kNone, StepEnd::kNone, StepEnd::kNone};
  const std::vector<StepEnd> closed = {StepEnd::kNone, StepEnd::kNone, StepEnd::kTerminated};
  EXPECT_THROW(ComputeGae(kRewards, kValues, Vector::Zero(3), open, 0.9, 0.8), InputError);
  EXPECT_THROW(ComputeGae(kRewards, kValues, Vector::Zero(2), closed, 0.9, 0.8), InputError);
  EXPECT_THROW(ComputeGae(kRewards, kValues, Vector::Zero(3), closed, 1.5, 0.8), InputError);
}

}  // namespace
}  // namespace evb::rl
