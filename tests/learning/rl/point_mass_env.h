#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "core/base/check.h"
#include "core/base/random.h"
#include "learning/sim/environment.h"

namespace evb::rl::testing {

/// A deterministic 1-D point mass for learner tests: observation (x, v), action a force u clipped
/// to [-1, 1], v += dt u, x += dt v with dt = 0.1. Reward exp(-x^2) (1 at the target x = 0, never
/// negative, so ending an episode early never pays); the episode terminates when |x| > 4 and is
/// truncated after max_steps steps. Reset draws x0 ~ U(-2, 2), v0 ~ U(-0.1, 0.1) from the seed.
class PointMass : public sim::Environment {
 public:
  static constexpr double kDt = 0.1;
  static constexpr double kLimit = 4.0;

  explicit PointMass(int max_steps = 100) : max_steps_(max_steps) {}

  std::string name() const override { return "PointMass"; }
  int obs_dim() const override { return 2; }
  int act_dim() const override { return 1; }
  int max_episode_steps() const override { return max_steps_; }
  Eigen::VectorXd action_low() const override { return Eigen::VectorXd::Constant(1, -1.0); }
  Eigen::VectorXd action_high() const override { return Eigen::VectorXd::Constant(1, 1.0); }

  Eigen::VectorXd Reset(uint64_t seed) override {
    Rng rng(seed);
    x_ = 4.0 * Uniform01(rng) - 2.0;
    v_ = 0.2 * Uniform01(rng) - 0.1;
    t_ = 0;
    return Observation();
  }

  sim::StepResult Step(const Eigen::VectorXd& action) override {
    EVB_THROW_UNLESS(action.size() == 1 && action.allFinite(), "PointMass takes one finite action");
    const double u = std::clamp(action[0], -1.0, 1.0);
    v_ += kDt * u;
    x_ += kDt * v_;
    ++t_;
    sim::StepResult r;
    r.observation = Observation();
    r.reward = std::exp(-x_ * x_);
    r.terminated = std::abs(x_) > kLimit;
    r.truncated = !r.terminated && t_ >= max_steps_;
    return r;
  }

 private:
  Eigen::VectorXd Observation() const { return Eigen::Vector2d(x_, v_); }

  int max_steps_;
  double x_ = 0.0;
  double v_ = 0.0;
  int t_ = 0;
};

}  // namespace evb::rl::testing
