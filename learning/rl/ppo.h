#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/base/types.h"
#include "core/nn/adam.h"
#include "learning/rl/policy_updater.h"

namespace evb::rl {

/// PPO settings; the defaults are the usual MuJoCo ones (Schulman et al. 2017 and OpenAI
/// baselines' ppo2 mujoco defaults): 2048 steps, 10 epochs of minibatches of 64, clip 0.2,
/// Adam 3e-4, gamma 0.99, lambda 0.95, value coefficient 0.5, entropy coefficient 0, global
/// gradient norm clipped at 0.5, value loss clipped like the ratio, advantages normalised per
/// minibatch. Networks of 2 x 64 tanh go with these (PpoPolicyOptions / PpoValueOptions).
struct PpoOptions {
  int steps_per_batch = 2048;
  double gamma = 0.99;
  double lambda = 0.95;
  int epochs = 10;              ///< passes over the batch per update
  int minibatch = 64;           ///< rows per Adam step (the last one of a pass may be smaller)
  double clip = 0.2;            ///< ratio clip epsilon (also the value clip)
  double learning_rate = 3e-4;  ///< Adam step size (of the first update when annealed)
  double value_coef = 0.5;      ///< weight of the value loss in the joint loss
  double entropy_coef = 0.0;    ///< weight of the entropy bonus
  double max_grad_norm = 0.5;   ///< global gradient norm clip (<= 0: none)
  bool clip_value_loss = true;  ///< baselines' clipped value loss
  int anneal_updates = 0;       ///< > 0: learning rate falls linearly to 0 over this many updates
  double target_kl = 0.0;  ///< > 0: no further epochs once the batch-mean KL to the old policy exceeds this
};

/// 2 x 64 tanh policy and value networks (the usual PPO MuJoCo architecture).
PolicyOptions PpoPolicyOptions();
ValueOptions PpoValueOptions();

/// One minibatch of PPO's joint loss, for the updater and for gradient checks.
struct PpoMinibatch {
  RowMatrix z;
  RowMatrix act;
  Vector advantages;  ///< already normalised
  Vector returns;
  Vector old_values;
  Vector old_log_prob;
};

/// The joint loss L = mean_i max(-adv_i r_i, -adv_i clip(r_i, 1 - eps, 1 + eps))
/// - entropy_coef H + value_coef * 0.5 mean_i max((V_i - R_i)^2, (V_clip_i - R_i)^2) with
/// r_i = exp(log pi(a_i|z_i) - old_log_prob_i) and V_clip = V_old + clip(V - V_old, -eps, eps)
/// (the plain squared error when clip_value_loss is off). Writes dL/d[theta_pi, theta_V] into grad
/// when not null, and the fraction of clipped ratios into clip_fraction when not null.
double PpoLoss(const GaussianPolicy& policy, const nn::Mlp& value_net, const PpoMinibatch& mb,
               const PpoOptions& options, Vector* grad = nullptr, double* clip_fraction = nullptr);

/// Proximal policy optimisation with the clipped objective (Schulman et al. 2017) as in baselines'
/// ppo2: epochs of shuffled minibatches, one Adam over the policy and value parameters together
/// (the value network of agent.value is trained here; ValueOptions' own schedule is unused).
class PpoUpdater : public PolicyUpdater {
 public:
  /// Throws InputError for options out of range.
  explicit PpoUpdater(const PpoOptions& options = {});
  std::string name() const override { return "ppo"; }
  RolloutSettings rollout_settings() const override;
  UpdateStats Update(Agent& agent, const UpdateBatch& batch, Rng& rng) override;
  /// The state is the update count and the Adam moments (absent before the first update).
  void Save(ByteWriter& out) const override;
  void Load(ByteReader& in) override;

  /// The options in use and the number of updates done.
  const PpoOptions& options() const { return options_; }
  int64_t updates() const { return updates_; }

 private:
  PpoOptions options_;
  int64_t updates_ = 0;
  std::optional<nn::Adam> adam_;
};

}  // namespace evb::rl
