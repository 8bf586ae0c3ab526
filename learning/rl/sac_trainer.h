#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "learning/rl/csv_log.h"
#include "core/base/random.h"
#include "learning/rl/replay_buffer.h"
#include "learning/rl/rollout.h"
#include "learning/rl/sac.h"
#include "learning/sim/environment.h"

namespace evb::rl {

/// ln 0.9 / ln 0.5 = 0.15200 to five figures: the power that turns the support reward of
/// `reward_fit --calibration-r 0.5` into that of the default calibration (r* = 0.9 at the same
/// held-out quantile), the default of SacTrainerOptions::smooth_reward_power and of the flags
/// that set it.
inline constexpr double kDefaultSmoothRewardPower = 0.152;

/// Settings of the off-policy training loop around Sac.
struct SacTrainerOptions {
  SacOptions sac;
  int64_t replay_capacity = 1'000'000;
  int64_t random_steps = 5000;   ///< uniformly random actions for the first steps (exploration)
  int64_t update_after = 1000;   ///< no gradient update before the buffer holds this many
  double updates_per_step = 1.0; ///< update-to-data ratio (0.5: one update every two steps)
  /// Environment steps between reward scoring and updates: the chunk's rows are scored in one
  /// RewardSource call when they enter the buffer, then chunk x updates_per_step updates follow.
  int chunk_steps = 50;
  int steps_per_iteration = 1000;  ///< one progress row (and checkpoint unit) per iteration
  int eval_every = 10;             ///< iterations between evaluations of the mean action (0: none)
  int eval_episodes = 5;
  uint64_t eval_seed = 1'000'000;  ///< evaluation episode e resets with eval_seed + e
  std::string csv_path;            ///< progress log (empty: none)
  /// 0: the learner takes the source's reward r as it is. > 0: it takes log(max(r, floor)), a
  /// dense reward for a support reward r = exp(-tau Omega) (it is -tau Omega, clipped), and the
  /// absorbing state gets log(floor), the value of a state off the expert's support (this
  /// replaces sac.absorbing_reward). Must be in [0, 1).
  double log_reward_floor = 0;
  /// 1: the source's reward as it is. In (0, 1): the learner takes min(r, cap) / cap, so every
  /// transition whose support reward reaches the cap is worth 1 and no state inside that level
  /// set is worth more than another: the support as a set, not as a density, which takes away
  /// the pull toward the support's densest part (issue 18, docs/learners.md). Applied before
  /// log_reward_floor.
  double reward_cap = 1;
  /// 0: the source's reward as it is. > 0: the learner takes (r + w r^k) / (1 + w), w this
  /// weight and k smooth_reward_power in (0, 1). For a support reward r = exp(-tau Omega), r^k
  /// is the same reward at k times the model's tau: smoother, so off the expert's support, where
  /// r is about 0, it still rises toward the support (kDefaultSmoothRewardPower turns the reward
  /// of `reward_fit --calibration-r 0.5` into that of the default calibration). Applied first,
  /// before reward_cap and log_reward_floor.
  double smooth_reward_weight = 0;
  double smooth_reward_power = kDefaultSmoothRewardPower;
  /// Demonstration replay (AddDemonstrations). 0: the expert's transitions join the agent's
  /// buffer, so their share of a minibatch falls as the agent's arrive (0.4% of a 1M buffer).
  /// In (0, 1): they are kept in a buffer of their own and every minibatch takes
  /// round(demo_share x batch) rows from it, the rest from the agent's (0.5: symmetric
  /// sampling, as RLPD does); updates start once the agent's buffer holds update_after.
  double demo_share = 0;
};

/// One iteration's figures (a progress row).
struct SacIterationStats {
  int64_t iteration = 0, total_steps = 0, total_episodes = 0, updates = 0;
  int episodes = 0;                   ///< training episodes that ended in this iteration
  double mean_true_return = 0;        ///< their mean true return (NaN when none)
  double mean_episode_length = 0;     ///< their mean length (NaN when none)
  double mean_true_reward = 0, mean_learned_reward = 0;  ///< per step of this iteration
  double eval_return = 0;             ///< mean true return of the mean action (NaN when not evaluated)
  SacUpdateStats update;              ///< the iteration's last update
  double seconds = 0, steps_per_second = 0, updates_per_second = 0;
  double update_seconds = 0;          ///< of seconds, the gradient updates
  double reward_seconds = 0;          ///< of seconds, scoring transitions
};

/// The off-policy loop: steps one environment in process with the SAC actor (squashed actions
/// mapped to the environment's bounds), scores each chunk's transitions once with the reward
/// source (the environment's reward when null) as they enter the replay buffer, and runs
/// gradient updates at the configured update-to-data ratio. True terminations are stored as
/// terminal (absorbing); time-limit truncations keep their final observation and bootstrap. The
/// true reward is recorded for evaluation only. Every random choice comes from one generator
/// seeded at construction and kept in checkpoints.
///
/// Threading: not thread-safe; env, eval_env and rewards must outlive the trainer.
class SacTrainer {
 public:
  /// env is trained on, eval_env (may be env's twin; not null) evaluates; InputError for bad options.
  SacTrainer(sim::Environment& env, sim::Environment& eval_env, RewardSource* rewards,
             const SacTrainerOptions& options, uint64_t seed);
  ~SacTrainer();

  /// Runs one iteration (steps_per_iteration environment steps) and logs it.
  SacIterationStats RunIteration();

  /// Demonstration replay: the expert's transitions (consecutive rows of each traj_len-row
  /// trajectory of obs and act, environment units; the last row of a trajectory has no successor
  /// and is left out; none is terminal) enter the replay buffer with the reward source's reward
  /// (the true reward is unknown for them: with no source this is refused), before any step of
  /// the agent. The critic then values the expert's states and actions from the first update;
  /// the actor is trained only through the critic (no behaviour-cloning loss). Actions are
  /// mapped into the actor's (-1, 1) and clipped there. With options.demo_share > 0 they go into
  /// a buffer of their own (demonstrations()). Returns the transitions added; call once,
  /// on a fresh trainer (InputError otherwise, or for mismatched shapes).
  int64_t AddDemonstrations(const RowMatrix& obs, const RowMatrix& act, int traj_len);
  /// True returns of episodes with the mean action, episode e reset with seed + e.
  std::vector<double> Evaluate(int episodes, uint64_t seed);

  int64_t iteration() const { return iteration_; }
  int64_t total_steps() const { return total_steps_; }
  const Sac& sac() const { return sac_; }
  Sac& mutable_sac() { return sac_; }
  const ReplayBuffer& buffer() const { return buffer_; }
  /// The demonstrations' own buffer (empty unless demo_share > 0 and AddDemonstrations ran).
  const ReplayBuffer& demonstrations() const { return demos_; }

  /// Writes / reads learner, buffer, generator and counters, atomically; a loaded run starts a
  /// new episode (the environment's state is not saved). InputError naming the file on failure.
  void SaveCheckpoint(const std::string& path) const;
  void LoadCheckpoint(const std::string& path);

  /// The progress log's columns.
  static const std::vector<std::string>& CsvColumns();
  /// A one-line progress report.
  static std::string ProgressLine(const SacIterationStats& s);

 private:
  // the source's rewards as the learner stores them (reward_cap, then log_reward_floor)
  void ToLearnerReward(Vector* reward) const;
  Eigen::VectorXd ToEnvAction(const FloatRows& a) const;
  SacUpdateStats Update();  // one gradient update on a minibatch of the buffer(s)

  sim::Environment& env_;
  sim::Environment& eval_env_;
  RewardSource* rewards_;
  SacTrainerOptions options_;
  Sac sac_;
  ReplayBuffer buffer_;
  ReplayBuffer demos_;  // demo_share > 0: the expert's transitions
  ReplayBatch batch_;   // a mixed minibatch's rows
  Rng rng_;
  std::unique_ptr<CsvLog> csv_;
  Eigen::VectorXd low_, high_;

  int64_t iteration_ = 0, total_steps_ = 0, total_episodes_ = 0;
  double update_debt_ = 0;  // updates owed at the update-to-data ratio
  bool in_episode_ = false;
  Eigen::VectorXd obs_;
  double episode_return_ = 0;
  int episode_length_ = 0;
};

}  // namespace evb::rl
