#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/base/serialize.h"
#include "learning/rl/float_adam.h"
#include "learning/rl/float_mlp.h"
#include "core/base/random.h"
#include "learning/rl/replay_buffer.h"
#include "learning/rl/squashed_gaussian_policy.h"

namespace evb::rl {

/// Hyper-parameters of Sac; the defaults are SAC's usual MuJoCo settings (Haarnoja et al. 2018b)
/// except the network width, chosen for one core (docs/learners.md has the measurements).
struct SacOptions {
  std::vector<int> hidden = {256, 256};  ///< actor and critic hidden widths (ReLU)
  int batch_size = 256;
  float gamma = 0.99f;           ///< discount
  float polyak = 0.005f;         ///< target network rate: target := (1 - polyak) target + polyak online
  float actor_lr = 3e-4f;
  float critic_lr = 3e-4f;
  float alpha_lr = 3e-4f;
  float initial_alpha = 1.0f;    ///< entropy temperature at the start (learned from there)
  /// Target entropy of the automatic temperature; NaN: -act_dim (SAC's heuristic).
  float target_entropy = std::numeric_limits<float>::quiet_NaN();
  float reward_scale = 1.0f;     ///< the critic learns from reward_scale * r
  /// Reward of the absorbing state a true termination leads to (DAC, Kostrikov et al. 2019), in
  /// the reward's own units (before reward_scale). The absorbing state only leads to itself, so its
  /// value is absorbing_reward / (1 - gamma) in closed form; 0 (a support reward's value off the
  /// expert's support) is the same as not bootstrapping through terminations.
  float absorbing_reward = 0.0f;
};

/// What one gradient update measured.
struct SacUpdateStats {
  float critic_loss = 0;  ///< mean of the two critics' 0.5 (Q - y)^2
  float actor_loss = 0;   ///< mean of alpha log pi - min(Q1, Q2) at the policy's actions
  float alpha = 0;        ///< temperature used in this update
  float entropy = 0;      ///< -mean log pi of the policy's actions (nats)
  float q_mean = 0;       ///< mean Q1 on the batch
};

/// Soft actor-critic on float32 Eigen networks: a tanh-squashed Gaussian actor, twin Q critics
/// with Polyak-averaged target copies (the minimum of the two targets in the TD target), and an
/// entropy temperature alpha = exp(log_alpha) learned towards a target entropy.
///
/// One Update on a batch (s, a, r, s', d):
///   critics: y = c r + gamma [(1 - d)(min_k Q'_k(s', a') - alpha log pi(a' | s')) + d V_abs],
///            a' ~ pi(. | s'), c = reward_scale, V_abs = c absorbing_reward / (1 - gamma);
///            minimise 0.5 mean (Q_k(s, a) - y)^2 for k = 1, 2;
///   actor:   minimise mean(alpha log pi(a~ | s) - min_k Q_k(s, a~)), a~ reparameterised;
///   alpha:   minimise -log_alpha mean(log pi(a~ | s) + target_entropy);
///   targets: theta'_k := (1 - polyak) theta'_k + polyak theta_k.
///
/// Threading: not thread-safe.
class Sac {
 public:
  Sac() = default;
  /// A learner for obs_dim observations and act_dim actions in (-1, 1), networks initialised from
  /// seed; InputError for bad options.
  Sac(int obs_dim, int act_dim, const SacOptions& options, uint64_t seed);

  /// One gradient update of critics, actor, temperature and targets; noise from rng.
  SacUpdateStats Update(const ReplayBatch& batch, Rng& rng);
  /// Samples batch_size transitions from buffer with rng and updates on them.
  SacUpdateStats Update(const ReplayBuffer& buffer, Rng& rng);

  /// A sampled action in (-1, 1) for each row of obs (exploration).
  FloatRows Act(const FloatRows& obs, Rng& rng) const;
  /// The deterministic action tanh(mu(s)) (evaluation).
  FloatRows MeanAction(const FloatRows& obs) const { return actor_.MeanAction(obs); }

  /// The TD targets y of the critic update for a batch and the next actions' noise (n x act_dim):
  /// exposed so tests can check the bootstrap and absorbing-state masks.
  FloatVector Targets(const ReplayBatch& batch, const FloatRows& next_eps) const;

  int obs_dim() const { return actor_.obs_dim(); }
  int act_dim() const { return actor_.act_dim(); }
  const SacOptions& options() const { return options_; }
  float alpha() const { return std::exp(log_alpha_[0]); }
  float target_entropy() const { return target_entropy_; }
  int64_t updates() const { return updates_; }
  const SquashedGaussianPolicy& actor() const { return actor_; }
  SquashedGaussianPolicy& mutable_actor() { return actor_; }
  /// Critic k (0 or 1) and its target copy.
  const FloatMlp& critic(int k) const { return q_[k]; }
  FloatMlp& mutable_critic(int k) { return q_[k]; }
  const FloatMlp& target_critic(int k) const { return q_target_[k]; }

  /// Appends / reads networks, optimiser states, temperature and options (checkpoints).
  void Save(ByteWriter& out) const;
  static Sac Load(ByteReader& in);

 private:
  FloatRows StandardNormalRows(Eigen::Index rows, Rng& rng) const;

  SacOptions options_;
  float target_entropy_ = 0;
  SquashedGaussianPolicy actor_;
  FloatMlp q_[2], q_target_[2];
  FloatAdam actor_adam_, q_adam_[2], alpha_adam_;
  FloatVector log_alpha_;  // one entry, a vector so FloatAdam steps it
  int64_t updates_ = 0;

  // scratch reused across updates (no allocation per update once sized)
  mutable FloatMlpWorkspace actor_ws_, q_ws_[2], target_ws_[2];
  mutable FloatRows qin_, dq_, d_in_[2];
  mutable SquashedSample sample_;
  FloatVector grad_;
  ReplayBatch batch_;
};

/// [obs, act] side by side into *out (resized): a critic's input.
void ConcatColumns(const FloatRows& obs, const FloatRows& act, FloatRows* out);

}  // namespace evb::rl
