#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "learning/sim/environment.h"
#include "learning/sim/model.h"

namespace evb::sim {

/// The terms of the last step's reward: reward = forward + healthy - ctrl_cost.
struct RewardTerms {
  double forward = 0.0;    ///< (x after - x before) / dt, x = qpos[0] (the rootx slide)
  double healthy = 0.0;    ///< alive bonus (Hopper, Walker2d: 1 on every step, as in Gym v2-v4)
  double ctrl_cost = 0.0;  ///< weight * ||action||^2 with the action as given (not clipped)
};

/// A Gym-style MuJoCo locomotion environment on one shared immutable mjModel and its own mjData.
/// Gym v2-v4 mechanics (gym-mujoco-facts.md section 1):
/// - Reset: mj_resetData, qpos = qpos0 + noise, qvel = noise, mj_forward (noise per subclass,
///   from a std::mt19937_64 seeded with the seed only; see core/base/random.h).
/// - Step: ctrl = action clipped to the control range, mj_step frame_skip times; the reward's
///   control cost uses the action as given.
/// - After every mj_step the mjData warning counters are read: any warning (bad qpos / qvel /
///   qacc, full contact buffer, ...) throws std::runtime_error naming it (e.g. mjWARN_BADQACC).
///   MuJoCo resets the data silently on bad numbers; this class never lets that pass.
/// - Once an episode has ended (terminated, truncated, or a step threw), Step throws
///   std::logic_error until Reset or SetState starts a new one.
/// Threading: one instance per thread; instances share the mjModel.
class MujocoEnvironment : public Environment {
 public:
  ~MujocoEnvironment() override;
  MujocoEnvironment(const MujocoEnvironment&) = delete;
  MujocoEnvironment& operator=(const MujocoEnvironment&) = delete;

  std::string name() const override { return name_; }
  int obs_dim() const override { return obs_dim_; }
  int act_dim() const override { return model_->nu; }
  int max_episode_steps() const override { return kMaxEpisodeSteps; }
  Eigen::VectorXd action_low() const override;
  Eigen::VectorXd action_high() const override;
  Eigen::VectorXd Reset(uint64_t seed) override;
  StepResult Step(const Eigen::VectorXd& action) override;

  static constexpr int kMaxEpisodeSteps = 1000;

  const mjModel& model() const { return *model_; }
  const ModelPtr& shared_model() const { return model_; }
  int frame_skip() const { return frame_skip_; }
  /// One environment step in simulated seconds: timestep * frame_skip.
  double dt() const { return model_->opt.timestep * frame_skip_; }
  /// Steps taken in the current episode.
  int elapsed_steps() const { return elapsed_steps_; }
  Eigen::VectorXd qpos() const;
  Eigen::VectorXd qvel() const;
  /// The observation of the current state.
  Eigen::VectorXd Observation() const;
  /// Names of the observation entries: the joint names of qpos[1:], then "v:" + joint names.
  std::vector<std::string> ObservationNames() const;
  /// Gym's is_healthy for the current state (HalfCheetah: always true).
  virtual bool IsHealthy() const = 0;
  /// Whether an unhealthy state ends the episode (false for HalfCheetah).
  virtual bool TerminatesWhenUnhealthy() const = 0;
  /// Velocities are clipped to +-this in the observation (infinity: not clipped).
  virtual double ObservationVelocityClip() const = 0;
  /// The alive bonus paid on every step (v2-v4: the terminal unhealthy step included).
  virtual double healthy_reward() const = 0;
  /// The control cost is ctrl_cost_weight() * ||action||^2 with the action as given.
  virtual double ctrl_cost_weight() const = 0;
  /// The reward terms of the last Step.
  const RewardTerms& last_reward_terms() const { return last_terms_; }

  /// Sets the full simulator state (qpos of size nq, qvel of size nv; finite), runs mj_forward and
  /// starts an episode at step 0 (as Gym's set_state). Returns the observation.
  Eigen::VectorXd SetState(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel);
  /// The state an observation holds: qpos = (x, obs[0 .. nq-2]), qvel = obs[nq-1 ..]. Throws
  /// evb::InputError if the observation has the wrong size or a clipped velocity (|v| >= clip),
  /// since then it does not hold the state.
  Eigen::VectorXd SetStateFromObservation(const Eigen::VectorXd& observation, double x = 0.0);

 protected:
  /// Throws evb::InputError if the model does not have nq planar joints and nu limited actuators.
  MujocoEnvironment(std::string name, ModelPtr model, int frame_skip, int nq, int nu);

  /// Adds the reset noise to qpos (already qpos0) and writes qvel (already zero).
  virtual void AddResetNoise(std::mt19937_64& rng, double* qpos, double* qvel) const = 0;

  const mjData& data() const { return *data_; }

 private:
  void ThrowIfWarned(const char* where);

  std::string name_;
  ModelPtr model_;
  mjData* data_ = nullptr;
  int frame_skip_;
  int obs_dim_;
  int elapsed_steps_ = 0;
  bool episode_active_ = false;
  RewardTerms last_terms_;
  Eigen::VectorXd ctrl_low_, ctrl_high_;
};

}  // namespace evb::sim
