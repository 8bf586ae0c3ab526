#pragma once

#include <memory>
#include <string>
#include <vector>

#include "learning/sim/mujoco_environment.h"

namespace evb::sim {

/// Gym Hopper v2-v4 (sim/models/hopper.xml): dt 0.008 (0.002 x 4, RK4); obs 11 = qpos[1:] (5) +
/// clip(qvel, +-10) (6); reward forward + 1 - 1e-3 ||a||^2; healthy iff the state is finite,
/// |qpos[2:]| < 100 and |qvel| < 100 (unclipped), z = qpos[1] > 0.7 and |qpos[2]| < 0.2; reset
/// noise U(+-5e-3) on qpos and qvel.
class Hopper final : public MujocoEnvironment {
 public:
  explicit Hopper(ModelPtr model = SharedModel("Hopper"));
  bool IsHealthy() const override;
  bool TerminatesWhenUnhealthy() const override { return true; }
  double ObservationVelocityClip() const override { return 10.0; }
  double healthy_reward() const override { return 1.0; }
  double ctrl_cost_weight() const override { return 1e-3; }

 private:
  void AddResetNoise(std::mt19937_64& rng, double* qpos, double* qvel) const override;
};

/// Gym Walker2d v2-v4 (sim/models/walker2d.xml): dt 0.008 (0.002 x 4, RK4); obs 17 = qpos[1:] (8)
/// + clip(qvel, +-10) (9); reward forward + 1 - 1e-3 ||a||^2; healthy iff 0.8 < z < 2 and
/// -1 < qpos[2] < 1; reset noise U(+-5e-3) on qpos and qvel.
class Walker2d final : public MujocoEnvironment {
 public:
  explicit Walker2d(ModelPtr model = SharedModel("Walker2d"));
  bool IsHealthy() const override;
  bool TerminatesWhenUnhealthy() const override { return true; }
  double ObservationVelocityClip() const override { return 10.0; }
  double healthy_reward() const override { return 1.0; }
  double ctrl_cost_weight() const override { return 1e-3; }

 private:
  void AddResetNoise(std::mt19937_64& rng, double* qpos, double* qvel) const override;
};

/// Gym HalfCheetah v2-v4 (sim/models/half_cheetah.xml): dt 0.05 (0.01 x 5, Euler); obs 17 =
/// qpos[1:] (8) + qvel (9), unclipped; reward forward - 0.1 ||a||^2; never terminates; reset
/// noise qpos + U(+-0.1), qvel = 0.1 N(0, 1).
class HalfCheetah final : public MujocoEnvironment {
 public:
  explicit HalfCheetah(ModelPtr model = SharedModel("HalfCheetah"));
  bool IsHealthy() const override { return true; }
  bool TerminatesWhenUnhealthy() const override { return false; }
  double ObservationVelocityClip() const override;
  double healthy_reward() const override { return 0.0; }
  double ctrl_cost_weight() const override { return 0.1; }

 private:
  void AddResetNoise(std::mt19937_64& rng, double* qpos, double* qvel) const override;
};

/// The valid environment names: "Hopper", "Walker2d", "HalfCheetah".
const std::vector<std::string>& EnvironmentNames();

/// A new environment on the shared model of its kind, or on `model` if given (an edited model
/// file, see LoadModelFile; it must have the same joints and actuators). Throws evb::InputError
/// naming the valid names for an unknown one.
std::unique_ptr<MujocoEnvironment> MakeMujocoEnvironment(const std::string& name, ModelPtr model = nullptr);
std::unique_ptr<Environment> MakeEnvironment(const std::string& name);

}  // namespace evb::sim
