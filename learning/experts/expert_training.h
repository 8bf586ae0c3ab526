#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "learning/rl/agent.h"

namespace evb::experts {

/// Everything that fixes an expert training run. The run directory remembers it (settings.txt);
/// a resumed run must use the same settings except the step budget, which may grow.
struct ExpertSettings {
  std::string env;                     ///< "Hopper", "Walker2d" or "HalfCheetah"
  std::string algo = "ppo";            ///< "ppo" or "trpo"
  int64_t steps = 3'000'000;           ///< environment step budget (rounded up to whole batches)
  uint64_t seed = 1;                   ///< seeds the networks, the update's shuffling and the rollouts
  std::vector<int> hidden = {64, 64};  ///< policy and value hidden layer widths
  int batch = 2048;                    ///< environment steps per iteration
  double learning_rate = 3e-4;  ///< PPO Adam step size (annealed linearly to 0 over the budget when anneal)
  bool anneal = true;           ///< PPO learning-rate annealing over the budget
  double init_log_std = 0.0;    ///< the policy's initial log standard deviation, every action dimension
  double target_kl = 0.0;     ///< PPO: > 0 stops an update's epochs once the KL to the old policy exceeds it
  double reward_scale = 0.1;  ///< the learner sees reward_scale * true reward (the logs show true returns)
  int checkpoint_every = 5;   ///< iterations between checkpoints
  int eval_episodes = 10;     ///< final evaluation episodes (deterministic and stochastic each)
  /// > 0: every select_every iterations the mean action is evaluated on select_episodes episodes
  /// with their own reset seeds (seed + 2,000,000 + i, never used by training or the final
  /// evaluation), and the best policy so far is kept; at the end it becomes expert.actor. 0: off,
  /// the last policy is the expert.
  int select_every = 0;
  int select_episodes = 10;  ///< episodes per selection evaluation

  /// The settings as "key value" lines (everything but the budget), the text settings.txt holds.
  std::string Describe() const;
  /// Throws InputError naming the bad setting and its valid range.
  void Validate() const;
  /// Iterations the budget takes: ceil(steps / batch).
  int64_t iterations() const { return (steps + batch - 1) / batch; }
};

/// Returns of evaluation episodes, summarised.
struct ReturnSummary {
  std::vector<double> returns;  ///< one per episode
  std::vector<int> lengths;     ///< steps per episode
  double mean = 0.0;            ///< mean return
  double std = 0.0;             ///< population standard deviation of the returns
};

/// What a finished (or already finished) run reports; also DIR/final.json.
struct ExpertResult {
  int64_t iterations = 0;            ///< training iterations done
  int64_t steps = 0;                 ///< environment steps of training
  int64_t episodes = 0;              ///< training episodes finished
  double train_seconds = 0.0;        ///< sum of the iterations' wall times (progress.csv's seconds column)
  double steps_per_second = 0.0;     ///< steps / train_seconds
  ReturnSummary deterministic;       ///< the expert (expert.actor), mean action, held-out seeds
  ReturnSummary stochastic;          ///< the expert, sampled actions, held-out seeds
  bool selected = false;             ///< selection was on and chose the expert among its evaluations
  int64_t selected_iteration = 0;    ///< the iteration the expert's policy comes from
  double selection_mean = 0.0;       ///< its mean-action return on the selection seeds
  ReturnSummary last_deterministic;  ///< the last policy (last.actor), mean action, when selected
  ReturnSummary last_stochastic;     ///< the last policy, sampled actions, when selected
  bool resumed = false;              ///< this call started from a checkpoint
  bool already_done = false;         ///< final.json was up to date; nothing was trained or written
};

/// The files of a run directory.
struct RunFiles {
  explicit RunFiles(const std::string& dir);
  std::string dir, settings, checkpoint, csv, actor, final_json;
  std::string selection_csv;  ///< one row per selection evaluation (iteration, steps, mean, std, best)
  std::string best_actor;     ///< the best policy of the selection evaluations so far
  std::string best_json;      ///< which iteration best.actor is and its selection returns
  std::string last_actor;     ///< with selection on: the last policy, next to the chosen expert.actor
};

/// Trains an expert on the environment's true reward in directory dir, resuming from
/// dir/checkpoint when it exists (the CSV log is first cut back to the checkpoint's iteration, so
/// rows never repeat). Writes progress lines to progress (when not null), dir/progress.csv (one
/// row per iteration), a checkpoint every checkpoint_every iterations and at the end, and at the
/// end evaluates the policy and writes dir/expert.actor and then dir/final.json, each atomically.
/// With select_every > 0, every select_every iterations a checkpoint is saved and the mean action
/// evaluated on the selection seeds (dir/selection.csv); a new best is written to dir/best.actor and
/// dir/best.json; at the end the best (not the last) policy is evaluated on the held-out seeds and
/// becomes expert.actor, and the last one is kept as dir/last.actor with its own evaluation.
/// When final.json exists and the checkpoint already holds the budget, returns it unchanged
/// (already_done). Throws InputError for bad settings, a directory started with other settings or
/// an unreadable checkpoint.
ExpertResult TrainExpert(const ExpertSettings& settings, const std::string& dir, std::ostream* progress);

/// Returns of `episodes` full episodes, episode i reset with seed + i; mean actions when
/// deterministic, otherwise samples from rng.
ReturnSummary EvaluatePolicy(const std::string& env, const rl::Agent& agent, int episodes, uint64_t seed,
                             bool deterministic, Rng& rng);

}  // namespace evb::experts
