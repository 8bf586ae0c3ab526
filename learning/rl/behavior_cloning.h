#pragma once

#include <cstdint>
#include <vector>

#include "core/base/types.h"
#include "learning/rl/agent.h"

namespace evb::rl {

/// What behaviour cloning minimises.
enum class BcLoss : uint8_t {
  kNegativeLogLikelihood = 0,  ///< -mean log pi(a | z): trains the mean and the log-std
  kMeanSquaredError = 1,       ///< mean_i ||mu(z_i) - a_i||^2: trains the mean only
};

/// Behaviour-cloning settings (RED pre-trained HalfCheetah and Ant this way, method.md "RL"; the
/// schedule is not given there, so these are plain Adam defaults).
struct BcOptions {
  BcLoss loss = BcLoss::kNegativeLogLikelihood;
  int epochs = 20;              ///< shuffled passes over the rows
  int minibatch = 64;           ///< rows per Adam step (the last one of a pass may be smaller)
  double learning_rate = 1e-3;  ///< Adam step size
  uint64_t seed = 0;            ///< shuffling order
  bool fit_normalizer = true;   ///< first add the expert observations to the agent's normaliser
};

/// Loss after each epoch (on all rows), index 0 the loss before training.
struct BcReport {
  std::vector<double> loss;
};

/// The behaviour-cloning loss of policy on (z, act) rows and its gradient (into grad when not null).
double BcLossValue(const GaussianPolicy& policy, RowsRef z, RowsRef act, BcLoss loss, Vector* grad = nullptr);

/// Pre-trains agent.policy on expert (raw obs, act) rows with minibatch Adam on options.loss.
/// With fit_normalizer the normaliser is updated with obs first (unless frozen), so the policy
/// sees the expert states as normalised inputs. Throws InputError on mismatched or empty rows.
BcReport BehaviorClone(Agent& agent, RowsRef obs, RowsRef act, const BcOptions& options);

}  // namespace evb::rl
