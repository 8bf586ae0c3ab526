#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <string>

namespace evb::sim {

/// What one environment step returns (Gym's step tuple, without the info dict).
struct StepResult {
  Eigen::VectorXd observation;
  double reward = 0.0;     ///< the environment's true reward (evaluation only in imitation runs)
  bool terminated = false; ///< the health check failed: the episode ends, no bootstrap
  bool truncated = false;  ///< the step limit was reached: the episode ends, bootstrap the value
};

/// An episodic continuous-control environment. The RL learners and rollout workers see only this.
/// Threading: one instance per thread; instances may share immutable data (a MuJoCo mjModel).
class Environment {
 public:
  virtual ~Environment() = default;

  /// A short name, e.g. "Hopper".
  virtual std::string name() const = 0;
  virtual int obs_dim() const = 0;
  virtual int act_dim() const = 0;
  /// Steps after which an episode is truncated (Gym: 1000).
  virtual int max_episode_steps() const = 0;
  /// Actions are clipped to [action_low, action_high] inside Step.
  virtual Eigen::VectorXd action_low() const = 0;
  virtual Eigen::VectorXd action_high() const = 0;

  /// Starts an episode; the reset noise comes from a generator seeded with `seed` only.
  virtual Eigen::VectorXd Reset(uint64_t seed) = 0;
  /// Advances one environment step. Throws evb::InputError on an action of the wrong size or a
  /// non-finite action, and a std::runtime_error naming the warning if the simulation goes bad.
  virtual StepResult Step(const Eigen::VectorXd& action) = 0;
};

}  // namespace evb::sim
