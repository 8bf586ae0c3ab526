#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/base/types.h"
#include "learning/rl/agent.h"
#include "learning/rl/gae.h"
#include "core/base/random.h"
#include "learning/sim/environment.h"

namespace evb::rl {

/// N consecutive environment steps of one policy (episodes continue across batches).
struct RolloutBatch {
  RowMatrix obs;                    ///< n x obs_dim: the raw observation s_t each action was taken in
  RowMatrix act;                    ///< n x act_dim: the sampled actions (what log-probabilities are of)
  RowMatrix env_act;                ///< n x act_dim: the actions as executed, clipped to the action bounds
  Vector true_reward;               ///< n: the environment's reward (always recorded, for evaluation)
  Vector reward;                    ///< n: the learner's reward (true or learned; filled by the trainer)
  std::vector<uint8_t> terminated;  ///< n: the step's StepResult::terminated
  std::vector<uint8_t> truncated;   ///< n: the step's StepResult::truncated
  std::vector<StepEnd> ends;        ///< n: segment ends for GAE (terminated wins over truncated; the last
                                    ///< step of a batch cut mid-episode is kTruncated)
  std::vector<Eigen::Index> final_steps;  ///< the steps marked kTruncated, ascending
  RowMatrix final_obs;                    ///< one row per final_steps entry: s_{t+1}, to bootstrap V from
  std::vector<double> episode_returns;    ///< true returns of the episodes that ended in this batch
  std::vector<int> episode_lengths;       ///< their lengths in steps (including steps of earlier batches)

  /// Number of steps n.
  Eigen::Index steps() const { return obs.rows(); }
};

/// Where a learner's reward comes from. The default (no source) is the environment's true
/// reward; an imitation run plugs in a source that asks the reward server. Rewards are requested
/// once per batch, for all (s_t, executed a_t) rows at once.
class RewardSource {
 public:
  virtual ~RewardSource() = default;
  /// A short description for logs, e.g. "reward_server hopper_evb".
  virtual std::string name() const = 0;
  /// Writes one reward per row into rewards (resized to obs.rows()); may throw.
  virtual void Rewards(RowsRef obs, RowsRef act, Vector* rewards) = 0;
};

/// A RewardSource around a callable (tests, or a client object's member function).
class CallbackRewardSource : public RewardSource {
 public:
  using Callback = std::function<void(RowsRef obs, RowsRef act, Vector* rewards)>;
  /// A source named `name` calling `callback`; throws InputError for an empty callback.
  CallbackRewardSource(std::string name, Callback callback);
  std::string name() const override { return name_; }
  /// Calls the callback and checks that it gave one finite reward per row (InputError otherwise).
  void Rewards(RowsRef obs, RowsRef act, Vector* rewards) override;

 private:
  std::string name_;
  Callback callback_;
};

/// Collects batches of steps from one Environment with an Agent's policy. An episode that a batch
/// cuts continues in the next Collect call; a new episode resets with a seed drawn from the
/// caller's generator, which also drives the action noise, so (environment, generator state,
/// agent) fixes the batch bit for bit.
///
/// Threading: one collector per environment and thread.
class RolloutCollector {
 public:
  /// A collector stepping env (not owned; must outlive the collector).
  explicit RolloutCollector(sim::Environment& env);

  /// The next `steps` (>= 1) steps with actions sampled from agent.policy, or its mean action when
  /// deterministic. Throws InputError for an agent of the wrong shape; lets the environment's
  /// errors through (the episode in progress is then abandoned).
  RolloutBatch Collect(const Agent& agent, int steps, Rng& rng, bool deterministic = false);
  /// Abandons the episode in progress: the next Collect starts with a reset.
  void AbandonEpisode() { in_episode_ = false; }

  sim::Environment& environment() { return env_; }
  /// Episodes started since construction.
  int64_t episodes_started() const { return episodes_started_; }

 private:
  sim::Environment& env_;
  Vector low_;
  Vector high_;
  bool in_episode_ = false;
  Vector obs_;
  double episode_return_ = 0.0;
  int episode_length_ = 0;
  int64_t episodes_started_ = 0;
};

/// The batches one after another, as one batch (e.g. from several rollout workers). Valid for GAE
/// because every batch's last step ends its segment; final_steps are shifted to the joined
/// indices. Throws InputError for an empty list or batches of different widths.
RolloutBatch ConcatenateBatches(const std::vector<RolloutBatch>& parts);

/// True returns of `episodes` full episodes with the policy's deterministic mean action, episode i
/// reset with seed + i (the evaluation protocol of method.md: true environment return).
std::vector<double> EvaluateReturns(sim::Environment& env, const Agent& agent, int episodes, uint64_t seed);

/// The mean and population standard deviation of values (0, 0 when empty).
void MeanStd(const std::vector<double>& values, double* mean, double* std);

}  // namespace evb::rl
