#include "learning/sim/locomotion.h"

#include <cmath>
#include <limits>

#include "core/base/check.h"
#include "core/base/random.h"

namespace evb::sim {

namespace {

// Gym v2-v4 constants (gym-mujoco-facts.md section 1).
constexpr int kHopperFrameSkip = 4;
constexpr int kWalkerFrameSkip = 4;
constexpr int kCheetahFrameSkip = 5;
constexpr double kSmallResetNoise = 5e-3;   // Hopper, Walker2d: U(+-5e-3) on qpos and qvel
constexpr double kCheetahResetNoise = 0.1;  // HalfCheetah: qpos U(+-0.1), qvel 0.1 N(0, 1)

void UniformNoise(std::mt19937_64& rng, const mjModel& m, double scale, double* qpos, double* qvel) {
  for (int i = 0; i < m.nq; ++i) qpos[i] += Uniform(rng, -scale, scale);
  for (int i = 0; i < m.nv; ++i) qvel[i] += Uniform(rng, -scale, scale);
}

}  // namespace

Hopper::Hopper(ModelPtr model) : MujocoEnvironment("Hopper", std::move(model), kHopperFrameSkip, 6, 3) {}

bool Hopper::IsHealthy() const {
  const mjModel& m = model();
  const mjData& d = data();
  for (int i = 0; i < m.nq; ++i) {
    if (!std::isfinite(d.qpos[i])) return false;
  }
  for (int i = 0; i < m.nv; ++i) {
    if (!std::isfinite(d.qvel[i])) return false;
  }
  // state_vector()[2:] = qpos[2:] and all of qvel, strictly inside (-100, 100)
  for (int i = 2; i < m.nq; ++i) {
    if (!(std::abs(d.qpos[i]) < 100.0)) return false;
  }
  for (int i = 0; i < m.nv; ++i) {
    if (!(std::abs(d.qvel[i]) < 100.0)) return false;
  }
  return d.qpos[1] > 0.7 && std::abs(d.qpos[2]) < 0.2;
}

void Hopper::AddResetNoise(std::mt19937_64& rng, double* qpos, double* qvel) const {
  UniformNoise(rng, model(), kSmallResetNoise, qpos, qvel);
}

Walker2d::Walker2d(ModelPtr model)
    : MujocoEnvironment("Walker2d", std::move(model), kWalkerFrameSkip, 9, 6) {}

bool Walker2d::IsHealthy() const {
  const double z = data().qpos[1], angle = data().qpos[2];
  return z > 0.8 && z < 2.0 && angle > -1.0 && angle < 1.0;
}

void Walker2d::AddResetNoise(std::mt19937_64& rng, double* qpos, double* qvel) const {
  UniformNoise(rng, model(), kSmallResetNoise, qpos, qvel);
}

HalfCheetah::HalfCheetah(ModelPtr model)
    : MujocoEnvironment("HalfCheetah", std::move(model), kCheetahFrameSkip, 9, 6) {}

double HalfCheetah::ObservationVelocityClip() const { return std::numeric_limits<double>::infinity(); }

void HalfCheetah::AddResetNoise(std::mt19937_64& rng, double* qpos, double* qvel) const {
  const mjModel& m = model();
  for (int i = 0; i < m.nq; ++i) qpos[i] += Uniform(rng, -kCheetahResetNoise, kCheetahResetNoise);
  for (int i = 0; i < m.nv; ++i) qvel[i] += kCheetahResetNoise * StandardNormal(rng);
}

const std::vector<std::string>& EnvironmentNames() {
  static const std::vector<std::string> names = {"Hopper", "Walker2d", "HalfCheetah"};
  return names;
}

std::unique_ptr<MujocoEnvironment> MakeMujocoEnvironment(const std::string& name, ModelPtr model) {
  std::unique_ptr<MujocoEnvironment> env;
  if (name == "Hopper") env = std::make_unique<Hopper>(model ? model : SharedModel(name));
  if (name == "Walker2d") env = std::make_unique<Walker2d>(model ? model : SharedModel(name));
  if (name == "HalfCheetah") env = std::make_unique<HalfCheetah>(model ? model : SharedModel(name));
  if (env) return env;
  std::string valid;
  for (const auto& n : EnvironmentNames()) valid += (valid.empty() ? "" : ", ") + n;
  throw InputError("unknown environment '" + name + "' (valid: " + valid + ")");
}

std::unique_ptr<Environment> MakeEnvironment(const std::string& name) { return MakeMujocoEnvironment(name); }

}  // namespace evb::sim
