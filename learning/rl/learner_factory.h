#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "learning/rl/agent.h"
#include "learning/rl/gaussian_policy.h"
#include "learning/rl/policy_updater.h"
#include "learning/rl/ppo.h"
#include "learning/rl/trpo.h"
#include "learning/rl/value_function.h"

namespace evb::rl {

/// What a learner is built from: the algorithm, its networks and its update's options. Only the
/// options of `algo` are used.
struct LearnerSettings {
  std::string algo = "trpo";  ///< trpo or ppo
  PolicyOptions policy;
  ValueOptions value;
  TrpoOptions trpo;
  PpoOptions ppo;
  /// Environment steps per update of algo (its options' steps_per_batch).
  int steps_per_batch() const { return algo == "trpo" ? trpo.steps_per_batch : ppo.steps_per_batch; }
};

/// algo's defaults: TRPO with method.md's networks (PolicyOptions{}, ValueOptions{}), PPO with
/// the baselines' 2 x 64 tanh networks (PpoPolicyOptions(), PpoValueOptions()). Throws
/// InputError for another algo.
LearnerSettings DefaultLearnerSettings(const std::string& algo);

/// A learner: the agent (policy and value networks) and the updater that trains it.
struct Learner {
  Agent agent;
  std::unique_ptr<PolicyUpdater> updater;
};

/// The learner of settings for an environment of obs_dim observations and act_dim actions, its
/// networks initialised from seed. Throws InputError for an unknown algo.
Learner MakeLearner(const LearnerSettings& settings, int obs_dim, int act_dim, uint64_t seed);

}  // namespace evb::rl
