#pragma once

#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "core/base/types.h"
#include "learning/rl/behavior_cloning.h"

namespace evb::learner {

/// Evaluation episodes reset with seed + kEvalSeedOffset: seeds training never uses.
inline constexpr uint64_t kEvalSeedOffset = 1'000'000;

/// One learner run against a running reward_server: what `train_imitation` and `imitate` share.
struct LearnerRunConfig {
  std::string env;              ///< Hopper, Walker2d or HalfCheetah
  std::string model;            ///< the reward_server model of the learned reward
  int workers = 2;              ///< rollout workers (ids 0 .. workers-1)
  int64_t iterations = 100;     ///< the run's total iterations (a resumed run continues to this)
  std::string algo = "trpo";    ///< trpo (method.md settings) or ppo
  std::string dir;              ///< progress.csv, checkpoint and workers/ go here
  bool spawn_workers = true;    ///< false: workers started elsewhere with the same URL
  int steps_per_iteration = 0;  ///< 0: the updater's default (1024 TRPO, 2048 PPO)
  uint64_t seed = 1;
  std::string url;            ///< reward request URL; rollout traffic uses its port + 2 and + 3
  /// Reward servers by shard (protocol::ShardMap::Parse's form; "": the one server at url). The
  /// workers score on the shard that serves the model, and url then only places the rollout
  /// traffic. The run waits for the status of every shard a worker may use: the model's shard
  /// (by model) or every shard (by client: a worker's shard follows its random client id).
  std::string shards;
  std::string shard_by = "model";  ///< model or client
  int checkpoint_every = 10;  ///< iterations between checkpoints (and one at the end)
  std::chrono::milliseconds deadline{120000};        ///< one iteration's collection
  std::chrono::milliseconds reward_deadline{30000};  ///< a worker's reward requests
  std::chrono::milliseconds rerequest{1000};         ///< re-publication of a missing worker's update
  std::chrono::milliseconds server_timeout{3000};    ///< waiting for the server's status at start
  std::string worker_bin;                            ///< the rollout_worker program to spawn
  std::string
      auth_key_file;       ///< seals the rollout traffic and is handed to spawned workers (--auth-key-file)
  int eval_episodes = 10;  ///< episodes of the final policy's mean action (0: none)
  /// Continue from dir's checkpoint when there is one (its log is cut back to the checkpoint).
  /// Without it, a dir that already holds a run is refused.
  bool resume = false;
  /// Behaviour-cloning pre-training on these expert rows before the first iteration (not when
  /// resuming: the checkpoint holds the pre-trained policy). Empty rows: none.
  RowMatrix bc_obs, bc_act;
  rl::BcOptions bc;
};

/// What a run did.
struct LearnerRunResult {
  bool resumed = false;
  int64_t start_iteration = 0;  ///< the checkpoint's iteration when resumed, else 0
  int64_t iterations = 0;
  int64_t steps = 0;
  double wall_seconds = 0;             ///< this call's training loop
  double logged_seconds = 0;           ///< sum of the log's per-iteration seconds (all sessions)
  double worker_steps_per_second = 0;  ///< mean per worker, through reward_server
  int64_t rerequests = 0;
  std::vector<double> bc_loss;  ///< behaviour-cloning loss per epoch (index 0: before)
  /// Mean true return of the training episodes that ended in the last 5% of the steps (the
  /// paper's measure); NaN when none ended there.
  double final_return = 0;
  int final_return_episodes = 0;
  std::vector<double> eval_returns;  ///< true returns of the final policy's mean action
  double eval_mean = 0, eval_std = 0;
};

/// Runs the learner: waits for reward_server's status naming the model, spawns the workers
/// (unless told not to), trains until config.iterations with a progress line per iteration on out,
/// checkpoints, evaluates the final policy. Throws InputError for bad settings and RolloutError
/// when collection fails (a worker exits, a deadline passes, a reward failure), after checkpointing.
LearnerRunResult RunLearner(const LearnerRunConfig& config, std::ostream& out, std::ostream& err);

/// The mean true return of the training episodes that ended in the last `fraction` of the steps
/// of a progress.csv (rows with total_steps > (1 - fraction) x the last total_steps, each row's
/// mean weighted by its episodes); *episodes gets how many. NaN when none ended there.
double TailReturn(const std::string& progress_csv, double fraction, int* episodes);

/// Creates dir and its parents (InputError naming the one that cannot be made).
void MakeDirs(const std::string& dir);

}  // namespace evb::learner
