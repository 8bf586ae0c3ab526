#include "learning/sim/mujoco_environment.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "core/base/check.h"

namespace evb::sim {

MujocoEnvironment::MujocoEnvironment(std::string name, ModelPtr model, int frame_skip, int nq, int nu)
    : name_(std::move(name)), model_(std::move(model)), frame_skip_(frame_skip) {
  EVB_DEMAND(frame_skip_ >= 1);
  EVB_THROW_UNLESS(model_ != nullptr, name_ << ": no model");
  InstallMujocoHandlers();  // also for a model compiled elsewhere
  // planar: rootx, rootz, rooty, then hinges, one coordinate each
  EVB_THROW_UNLESS(model_->nq == nq && model_->nv == nq && model_->njnt == nq && model_->nu == nu,
                   name_ << ": the model has nq " << model_->nq << ", nv " << model_->nv << ", njnt "
                         << model_->njnt << ", nu " << model_->nu << "; expected " << nq << ", " << nq << ", "
                         << nq << ", " << nu);
  for (int i = 0; i < nu; ++i) {
    EVB_THROW_UNLESS(model_->actuator_ctrllimited[i], name_ << ": actuator " << i << " has no control range");
  }
  data_ = mj_makeData(model_.get());
  if (data_ == nullptr) throw std::runtime_error(name_ + ": mj_makeData failed");
  obs_dim_ = (model_->nq - 1) + model_->nv;
  ctrl_low_.resize(nu);
  ctrl_high_.resize(nu);
  for (int i = 0; i < nu; ++i) {
    ctrl_low_[i] = model_->actuator_ctrlrange[2 * i];
    ctrl_high_[i] = model_->actuator_ctrlrange[2 * i + 1];
  }
}

MujocoEnvironment::~MujocoEnvironment() { mj_deleteData(data_); }

Eigen::VectorXd MujocoEnvironment::action_low() const { return ctrl_low_; }
Eigen::VectorXd MujocoEnvironment::action_high() const { return ctrl_high_; }

Eigen::VectorXd MujocoEnvironment::qpos() const {
  return Eigen::Map<const Eigen::VectorXd>(data_->qpos, model_->nq);
}

Eigen::VectorXd MujocoEnvironment::qvel() const {
  return Eigen::Map<const Eigen::VectorXd>(data_->qvel, model_->nv);
}

Eigen::VectorXd MujocoEnvironment::Observation() const {
  const int nq = model_->nq, nv = model_->nv;
  const double clip = ObservationVelocityClip();
  Eigen::VectorXd obs(obs_dim_);
  for (int i = 1; i < nq; ++i) obs[i - 1] = data_->qpos[i];
  for (int i = 0; i < nv; ++i) obs[nq - 1 + i] = std::clamp(data_->qvel[i], -clip, clip);
  return obs;
}

std::vector<std::string> MujocoEnvironment::ObservationNames() const {
  // planar models: one dof per joint, joint j at qpos[j] and qvel[j]
  std::vector<std::string> names;
  for (int j = 1; j < model_->njnt; ++j) names.push_back(mj_id2name(model_.get(), mjOBJ_JOINT, j));
  for (int j = 0; j < model_->njnt; ++j)
    names.push_back(std::string("v:") + mj_id2name(model_.get(), mjOBJ_JOINT, j));
  return names;
}

void MujocoEnvironment::ThrowIfWarned(const char* where) {
  for (int w = 0; w < mjNWARNING; ++w) {
    if (data_->warning[w].number > 0) {
      episode_active_ = false;
      std::ostringstream msg;
      msg << name_ << ": MuJoCo warning " << WarningName(w) << " during " << where << " (episode step "
          << elapsed_steps_ << "): " << mju_warningText(w, data_->warning[w].lastinfo);
      throw std::runtime_error(msg.str());
    }
  }
}

Eigen::VectorXd MujocoEnvironment::Reset(uint64_t seed) {
  mj_resetData(model_.get(), data_);
  std::mt19937_64 rng(seed);
  AddResetNoise(rng, data_->qpos, data_->qvel);
  mj_forward(model_.get(), data_);
  elapsed_steps_ = 0;
  episode_active_ = true;
  last_terms_ = RewardTerms{};
  ThrowIfWarned("Reset");
  return Observation();
}

Eigen::VectorXd MujocoEnvironment::SetState(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel) {
  EVB_THROW_UNLESS(qpos.size() == model_->nq && qvel.size() == model_->nv,
                   name_ << ": SetState needs qpos of " << model_->nq << " and qvel of " << model_->nv
                         << ", got " << qpos.size() << " and " << qvel.size());
  EVB_THROW_UNLESS(qpos.allFinite() && qvel.allFinite(), name_ << ": SetState with a non-finite state");
  // Like Gym's set_state: only the state changes (no mj_resetData, which clears the whole 3 MB
  // arena and costs more than the step). The solver's warm start is cleared so that the result
  // does not depend on what the instance simulated before; ctrl is set by Step.
  Eigen::Map<Eigen::VectorXd>(data_->qpos, model_->nq) = qpos;
  Eigen::Map<Eigen::VectorXd>(data_->qvel, model_->nv) = qvel;
  mju_zero(data_->qacc_warmstart, model_->nv);
  mju_zero(data_->ctrl, model_->nu);
  data_->time = 0.0;
  data_->pstack = 0;  // nothing lives on MuJoCo's stack between calls (a MuJoCo error may leave it set)
  for (int w = 0; w < mjNWARNING; ++w) data_->warning[w].number = 0;
  mj_forward(model_.get(), data_);
  elapsed_steps_ = 0;
  episode_active_ = true;
  last_terms_ = RewardTerms{};
  ThrowIfWarned("SetState");
  return Observation();
}

Eigen::VectorXd MujocoEnvironment::SetStateFromObservation(const Eigen::VectorXd& observation, double x) {
  EVB_THROW_UNLESS(observation.size() == obs_dim_,
                   name_ << ": observation of " << observation.size() << " values, expected " << obs_dim_);
  const int nq = model_->nq, nv = model_->nv;
  const Eigen::VectorXd vel = observation.tail(nv);
  const double clip = ObservationVelocityClip();
  EVB_THROW_UNLESS((vel.array().abs() < clip).all(), name_ << ": the observation has a velocity clipped at +-"
                                                           << clip << ", so it does not hold the state");
  Eigen::VectorXd qpos(nq);
  qpos[0] = x;
  qpos.tail(nq - 1) = observation.head(nq - 1);
  return SetState(qpos, vel);
}

StepResult MujocoEnvironment::Step(const Eigen::VectorXd& action) {
  if (!episode_active_) {
    throw std::logic_error(
        name_ + ": Step without an active episode (call Reset after the episode ended or a step failed)");
  }
  EVB_THROW_UNLESS(action.size() == model_->nu,
                   name_ << ": action of " << action.size() << " values, expected " << model_->nu);
  EVB_THROW_UNLESS(action.allFinite(), name_ << ": non-finite action");
  // MuJoCo would clamp ctrl to ctrlrange itself; clamping here gives the same ctrl and keeps
  // d->ctrl within range for anyone reading it.
  for (int i = 0; i < model_->nu; ++i) data_->ctrl[i] = std::clamp(action[i], ctrl_low_[i], ctrl_high_[i]);
  const double x_before = data_->qpos[0];
  for (int w = 0; w < mjNWARNING; ++w) data_->warning[w].number = 0;
  episode_active_ = false;  // until the step has gone through
  for (int f = 0; f < frame_skip_; ++f) {
    mj_step(model_.get(), data_);  // a MuJoCo error throws (InstallMujocoHandlers)
    ThrowIfWarned("Step");
  }
  episode_active_ = true;
  ++elapsed_steps_;
  last_terms_.forward = (data_->qpos[0] - x_before) / dt();
  last_terms_.healthy = healthy_reward();
  last_terms_.ctrl_cost = ctrl_cost_weight() * action.squaredNorm();
  StepResult r;
  r.observation = Observation();
  r.reward = last_terms_.forward + last_terms_.healthy - last_terms_.ctrl_cost;
  r.terminated = TerminatesWhenUnhealthy() && !IsHealthy();
  r.truncated = elapsed_steps_ >= kMaxEpisodeSteps;
  if (r.terminated || r.truncated) episode_active_ = false;
  return r;
}

}  // namespace evb::sim
