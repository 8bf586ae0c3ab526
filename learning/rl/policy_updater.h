#pragma once

#include <string>

#include "core/base/serialize.h"
#include "core/base/types.h"
#include "learning/rl/agent.h"
#include "core/base/random.h"

namespace evb::rl {

/// One batch prepared for a policy update: normalised observations, actions and what GAE gave.
struct UpdateBatch {
  RowMatrix z;          ///< n x obs_dim: normalised observations
  RowMatrix act;        ///< n x act_dim: the sampled actions
  Vector advantages;    ///< n: GAE advantages (unnormalised; each updater normalises as it should)
  Vector returns;       ///< n: value targets (advantages + old values)
  Vector old_values;    ///< n: V(z) before the update
  Vector old_log_prob;  ///< n: log pi_old(a | z) of the policy that collected the batch
};

/// What an update did, for the progress line and the CSV log.
struct UpdateStats {
  double kl = 0.0;              ///< batch-mean KL(pi_old || pi_new) after the update
  double entropy = 0.0;         ///< the policy's entropy after the update
  double value_loss = 0.0;      ///< mean squared error of V against the returns after the update
  double surrogate_gain = 0.0;  ///< TRPO: surrogate improvement of the accepted step; PPO: decrease of the
                                ///< joint loss over the update (both on normalised advantages)
  int line_search_steps = 0;    ///< TRPO: backtracking steps taken (-1: no step accepted); PPO: 0
  double clip_fraction = 0.0;   ///< PPO: fraction of rows clipped in the last epoch run; TRPO: 0
};

/// Batch size and discounting an updater expects the trainer to use.
struct RolloutSettings {
  int steps_per_batch = 1024;
  double gamma = 0.97;
  double lambda = 0.97;
};

/// A policy-optimisation step (TRPO, PPO) with its own persistent state (optimiser moments,
/// update counters) that a checkpoint saves and restores.
///
/// Threading: not thread-safe.
class PolicyUpdater {
 public:
  virtual ~PolicyUpdater() = default;
  /// "trpo" or "ppo": stored in checkpoints and checked on load.
  virtual std::string name() const = 0;
  /// The batch size, gamma and lambda of the updater's options.
  virtual RolloutSettings rollout_settings() const = 0;
  /// Improves agent.policy and agent.value on the batch (the normaliser is left alone).
  virtual UpdateStats Update(Agent& agent, const UpdateBatch& batch, Rng& rng) = 0;
  /// Appends the persistent state; Load restores it into this updater (whose options stay as
  /// constructed) and throws FormatError on bytes that do not fit it.
  virtual void Save(ByteWriter& out) const = 0;
  virtual void Load(ByteReader& in) = 0;
};

/// (v - mean) / (std + 1e-8) with the population std: baselines' advantage normalisation.
Vector Standardize(const Vector& v);

}  // namespace evb::rl
