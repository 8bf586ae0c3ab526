#pragma once

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "learning/rl/agent.h"
#include "learning/rl/csv_log.h"
#include "learning/rl/policy_updater.h"
#include "core/base/random.h"
#include "learning/rl/rollout.h"
#include "learning/sim/environment.h"

namespace evb::rl {

/// Where a Trainer writes its log and checkpoints.
struct TrainerOptions {
  std::string csv_path;         ///< one row per iteration appended here (empty: no CSV log)
  std::string checkpoint_path;  ///< checkpoint file (empty: none written by Train)
  int checkpoint_every = 10;    ///< Train checkpoints every this many iterations and at its end (0: end only)
};

/// What one training iteration did.
struct IterationStats {
  int64_t iteration = 0;             ///< 1-based count of iterations done, this one included
  int64_t total_steps = 0;           ///< environment steps so far
  int64_t total_episodes = 0;        ///< episodes finished so far
  int episodes = 0;                  ///< episodes finished in this batch
  double mean_true_return = 0.0;     ///< mean true return of those episodes (NaN when none finished)
  double mean_episode_length = 0.0;  ///< their mean length (NaN when none finished)
  double mean_true_reward = 0.0;     ///< mean true reward per step of the batch
  double mean_learned_reward = 0.0;  ///< mean learner reward per step (equals the true one without a source)
  UpdateStats update;                ///< KL, entropy, value loss, ... of the policy update
  double seconds = 0.0;              ///< wall time of the iteration
  double steps_per_second = 0.0;     ///< batch steps / seconds (collection and update)
};

/// Turns a collected batch (its `reward` already the learner's) into an update batch: normalised
/// observations, V before the update, GAE advantages and returns with V(s_{t+1}) bootstrapped
/// at kTruncated steps, and the collecting policy's log-probabilities.
UpdateBatch PrepareUpdate(const Agent& agent, const RolloutBatch& batch, double gamma, double lambda);

/// The on-policy training loop shared by TRPO and PPO: collect a batch with the agent, take the
/// learner's reward (the environment's, or the RewardSource's), compute GAE with the updater's
/// gamma and lambda (terminated episodes not bootstrapped, truncated and batch-cut ones
/// bootstrapped from V(s_T)), update the policy and value function, then add the batch's
/// observations to the normaliser (unless frozen). Every random choice comes from one generator
/// seeded at construction and saved in checkpoints.
///
/// Checkpoints hold the agent (normaliser, policy, value function and its Adam state), the
/// updater's state (optimiser moments, counters), the iteration and step counters and the
/// generator state, framed with a magic, a version and a checksum and written atomically. A run
/// resumed from a checkpoint continues where it stopped, except that the episode in progress
/// at the checkpoint is abandoned (an Environment cannot be saved): the resumed run starts a new
/// episode.
///
/// Threading: not thread-safe.
class Trainer {
 public:
  /// Column names of the CSV log, in order.
  static const std::vector<std::string>& CsvColumns();

  /// A trainer stepping env (not owned; must outlive the trainer). Throws InputError when the
  /// agent's shape does not match the environment's or the updater is null.
  Trainer(sim::Environment& env, Agent agent, std::unique_ptr<PolicyUpdater> updater, uint64_t seed,
          TrainerOptions options = {});

  /// The learner's reward: source (not owned) instead of the environment's reward; nullptr
  /// restores the environment's reward. The true reward is recorded either way.
  void set_reward_source(RewardSource* source) { reward_source_ = source; }

  /// One iteration: collect, reward, GAE, update, normaliser, CSV row (when a log is set).
  IterationStats RunIteration();
  /// The iteration after collection, on a batch collected elsewhere (rollout workers; several
  /// workers' batches joined by ConcatenateBatches) with the current agent's policy and
  /// normaliser. collect_seconds is added to the iteration's wall time. Throws InputError when the
  /// batch's parts disagree with each other or with the environment's dimensions.
  IterationStats LearnFromBatch(RolloutBatch batch, double collect_seconds = 0.0);
  /// Runs iterations until iteration() reaches total_iterations, writing one progress line per
  /// iteration to progress (when not null) and checkpoints as TrainerOptions says.
  void Train(int64_t total_iterations, std::ostream* progress);

  /// Writes a checkpoint atomically (whole or not at all); throws InputError when it cannot.
  void SaveCheckpoint(const std::string& path) const;
  /// Restores a checkpoint written by a trainer with the same updater kind and agent shape;
  /// throws InputError naming the file and the problem (unreadable, wrong file, version,
  /// truncated, corrupted, another updater or shape).
  void LoadCheckpoint(const std::string& path);

  /// The agent being trained (mutable: e.g. to freeze the normaliser or pre-train by BC).
  const Agent& agent() const { return agent_; }
  Agent& mutable_agent() { return agent_; }
  const PolicyUpdater& updater() const { return *updater_; }
  /// Iterations done, environment steps taken and episodes finished (restored by LoadCheckpoint).
  int64_t iteration() const { return iteration_; }
  int64_t total_steps() const { return total_steps_; }
  int64_t total_episodes() const { return total_episodes_; }

  /// The human-readable progress line of one iteration (no newline).
  static std::string ProgressLine(const IterationStats& stats);

 private:
  std::vector<uint8_t> Serialize() const;
  void Deserialize(const std::vector<uint8_t>& bytes);

  sim::Environment& env_;
  Agent agent_;
  std::unique_ptr<PolicyUpdater> updater_;
  TrainerOptions options_;
  RolloutCollector collector_;
  Rng rng_;
  RewardSource* reward_source_ = nullptr;
  std::unique_ptr<CsvLog> csv_;
  int64_t iteration_ = 0;
  int64_t total_steps_ = 0;
  int64_t total_episodes_ = 0;
};

}  // namespace evb::rl
