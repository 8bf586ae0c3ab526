#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/base/types.h"
#include "learning/rl/agent.h"
#include "core/base/random.h"
#include "learning/sim/environment.h"

namespace evb::experts {

/// One recorded episode: the observation each action was taken in and the action as the policy
/// gave it (before the environment's clipping), in time order.
struct Episode {
  RowMatrix obs;            ///< length x obs_dim
  RowMatrix act;            ///< length x act_dim: raw policy samples (or mean actions)
  double true_return = 0;   ///< sum of the environment's rewards
  int length = 0;           ///< steps taken
  bool terminated = false;  ///< ended by the health check (not by the 1000-step limit)
  uint64_t seed = 0;        ///< the Reset seed
};

/// Runs one full episode from env.Reset(seed): mean actions when deterministic, otherwise samples
/// drawn from rng. Lets the environment's errors through.
Episode RunEpisode(sim::Environment& env, const rl::Agent& agent, uint64_t seed, bool deterministic,
                   Rng& rng);

/// What collect_demos does.
struct DemoOptions {
  std::string env;             ///< environment name
  int episodes = 4;            ///< trajectories to write
  uint64_t seed = 0;           ///< attempt k resets with seed + k; sampled actions from Rng(seed)
  bool deterministic = false;  ///< mean actions instead of samples
  bool keep_short = false;     ///< also keep episodes that terminate before the step limit
  int max_attempts = 0;        ///< episodes to try at most (0: 10 x episodes)
};

/// The collected demonstrations.
struct DemoSet {
  std::vector<Episode> kept;      ///< the trajectories written, in order
  int attempts = 0;               ///< episodes run
  std::vector<double> discarded;  ///< returns of the short episodes left out
};

/// Runs episodes of agent until `episodes` of them are kept: by default only full-length ones
/// (the bundled demonstrations are all 1000 steps), with keep_short every one. Throws InputError
/// for bad options or when max_attempts runs out first (naming how many were full length).
DemoSet CollectDemos(const DemoOptions& options, const rl::Agent& agent);

/// Writes prefix.observations.npy and prefix.actions.npy (float64, C order, the episodes' rows
/// one after another, the layout of data/README.md) and prefix.json (per-trajectory returns,
/// lengths, seeds, the settings), each atomically; returns the JSON text of prefix.json.
std::string WriteDemos(const std::string& prefix, const DemoOptions& options, const std::string& actor_path,
                       const DemoSet& demos);


}  // namespace evb::experts
