#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>

#include "core/model.h"
#include "learning/learner/learner_run.h"
#include "learning/rl/rollout.h"
#include "learning/rl/sac_trainer.h"

namespace evb::learner {

/// The off-policy (SAC) learner's settings; the defaults are the project's one setting for every
/// environment (docs/learners.md, "Off-policy learner: SAC", has the measurements behind them).
rl::SacTrainerOptions DefaultSacTrainerOptions();

/// One off-policy run: what `imitate --algo sac` and `train_sac` share.
struct OffPolicyRunConfig {
  std::string env;             ///< Hopper, Walker2d or HalfCheetah
  std::string dir;             ///< progress.csv, checkpoint, policy go here
  uint64_t seed = 1;
  int64_t env_steps = 1000000; ///< the run's total environment steps (rounded up to iterations)
  rl::SacTrainerOptions trainer = DefaultSacTrainerOptions();
  int checkpoint_every = 50;   ///< iterations between checkpoints (learner and replay buffer)
  int eval_episodes = 10;      ///< final evaluation episodes of the mean action (0: none)
  /// Continue from dir's checkpoint when there is one (the log is cut back to it); without it a
  /// dir holding a run is refused.
  bool resume = false;
  /// Delete the checkpoint (it holds the replay buffer, ~100-170 MB at 1M steps) once the run
  /// is finished and the final policy is saved as dir/policy.
  bool drop_finished_checkpoint = true;
  /// Demonstration replay (SacTrainer::AddDemonstrations) on a fresh run: the expert's rows
  /// (environment units) and their trajectory length; empty: none. A resumed run has them in
  /// its checkpointed buffer already.
  RowMatrix demo_obs, demo_act;
  int demo_traj_len = 1000;
};

/// Runs SAC in process on config.env with the learned reward from rewards (the environment's
/// true reward when null: for checking the learner only), printing a progress line per iteration
/// on out; checkpoints every checkpoint_every iterations and on the way out of an exception, so a
/// rerun with resume continues. The true reward is used for evaluation only. Fills the fields of
/// LearnerRunResult that apply (no workers: worker_steps_per_second and rerequests stay 0).
LearnerRunResult RunOffPolicy(const OffPolicyRunConfig& config, rl::RewardSource* rewards, std::ostream& out);

/// What `imitate --algo sac` may change of the default settings (each is the SacTrainerOptions
/// field of the same name; the defaults leave the learner as DefaultSacTrainerOptions has it).
struct OffPolicyImitationOptions {
  double demo_share = 0;        ///< `imitate --demo-share`: the demonstrations' share of a minibatch
  double reward_cap = 1;        ///< `imitate --reward-cap`: min(r, cap) / cap (1: none)
  double log_reward_floor = 0;  ///< `imitate --log-reward-floor`: log(max(r, floor)) (0: none)
  double smooth_reward_weight = 0;     ///< `imitate --smooth-reward-weight`: (r + w r^k) / (1 + w) (0: none)
  double smooth_reward_power = rl::kDefaultSmoothRewardPower;  ///< `imitate --smooth-reward-power`: its k
};

/// imitate's off-policy path (`imitate --algo sac`): RunOffPolicy with the default settings but
/// for options, and resume on, rewards from `rewards` or, when it is null, scored in process by
/// model (the reward reward_server would serve for it); demonstration replay of demo_obs / demo_act
/// (trajectories of demo_traj_len rows) unless they are empty (`imitate --demo-replay`).
LearnerRunResult RunOffPolicyImitation(const std::string& env, const std::string& dir, uint64_t seed,
                                       int64_t env_steps, int eval_episodes, const RewardModel& model,
                                       const RowMatrix& demo_obs, const RowMatrix& demo_act,
                                       int demo_traj_len, const OffPolicyImitationOptions& options,
                                       std::ostream& out, rl::RewardSource* rewards = nullptr);

}  // namespace evb::learner
