#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "core/base/check.h"
#include "learning/rl/agent.h"
#include "learning/sim/environment.h"

namespace evb::rl::testing {

/// A scripted environment for rollout bookkeeping tests: observation (k, tag) with k the steps
/// taken in the episode and tag = seed % 97 of its reset; reward k after the k-th step; the
/// episode terminates after terminate_at steps (when > 0), else it is truncated after max_steps.
/// Actions have one dimension bounded to [-0.5, 0.5] and are recorded in last_action(); FailOnceAt
/// scripts an environment error.
class CountingEnv : public sim::Environment {
 public:
  CountingEnv(int max_steps, int terminate_at) : max_steps_(max_steps), terminate_at_(terminate_at) {}

  std::string name() const override { return "Counting"; }
  int obs_dim() const override { return 2; }
  int act_dim() const override { return 1; }
  int max_episode_steps() const override { return max_steps_; }
  Eigen::VectorXd action_low() const override { return Eigen::VectorXd::Constant(1, -0.5); }
  Eigen::VectorXd action_high() const override { return Eigen::VectorXd::Constant(1, 0.5); }

  Eigen::VectorXd Reset(uint64_t seed) override {
    k_ = 0;
    tag_ = static_cast<double>(seed % 97);
    ++resets_;
    return Eigen::Vector2d(k_, tag_);
  }

  sim::StepResult Step(const Eigen::VectorXd& action) override {
    EVB_THROW_UNLESS(action.size() == 1, "CountingEnv takes one action");
    last_action_ = action[0];
    ++k_;
    if (k_ == fail_at_) {
      fail_at_ = 0;
      throw std::runtime_error("CountingEnv: scripted failure");
    }
    sim::StepResult r;
    r.observation = Eigen::Vector2d(k_, tag_);
    r.reward = k_;
    r.terminated = terminate_at_ > 0 && k_ == terminate_at_;
    r.truncated = !r.terminated && k_ >= max_steps_;
    return r;
  }

  /// The next step that reaches episode step k throws std::runtime_error (once).
  void FailOnceAt(int k) { fail_at_ = k; }
  int resets() const { return resets_; }
  double last_action() const { return last_action_; }

 private:
  int max_steps_;
  int terminate_at_;
  int k_ = 0;
  double tag_ = 0.0;
  int resets_ = 0;
  int fail_at_ = 0;
  double last_action_ = 0.0;
};

/// A small agent for CountingEnv with wide actions (log-std 1), so that clipping to [-0.5, 0.5]
/// happens.
inline Agent CountingAgent(uint64_t seed) {
  PolicyOptions po;
  po.hidden = {4};
  po.init_log_std = 1.0;
  ValueOptions vo;
  vo.hidden = {4};
  return Agent::Make(2, 1, po, vo, seed);
}

}  // namespace evb::rl::testing
