#include "learning/learner/off_policy_run.h"

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <ostream>

#include "core/base/check.h"
#include "core/io/npy.h"
#include "learning/learner/model_reward_source.h"
#include "learning/rl/csv_log.h"
#include "learning/sim/locomotion.h"

namespace evb::learner {

namespace {

constexpr double kTailFraction = 0.05;  // final_return: the last 5% of the steps, as RunLearner

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace

rl::SacTrainerOptions DefaultSacTrainerOptions() {
  rl::SacTrainerOptions o;
  // 2 x 128 and batch 128: 1M Hopper or Walker2d steps in about 30 minutes of one core
  // (scripts/sac_speed.py; SAC's usual 2 x 256 would take about 2.7 hours)
  o.sac.hidden = {128, 128};
  o.sac.batch_size = 128;
  o.updates_per_step = 1.0;
  o.random_steps = 10000;
  o.update_after = 1000;
  o.steps_per_iteration = 1000;
  o.eval_every = 10;
  o.eval_episodes = 5;
  return o;
}

LearnerRunResult RunOffPolicy(const OffPolicyRunConfig& config, rl::RewardSource* rewards, std::ostream& out) {
  EVB_THROW_UNLESS(!config.dir.empty(), "the run needs an output directory (--out)");
  EVB_THROW_UNLESS(config.env_steps >= 1, "--env-steps must be >= 1, got " << config.env_steps);
  EVB_THROW_UNLESS(config.checkpoint_every >= 1, "--checkpoint-every must be >= 1, got " << config.checkpoint_every);
  EVB_THROW_UNLESS(config.eval_episodes >= 0, "--eval-episodes must be >= 0, got " << config.eval_episodes);
  const std::string& dir = config.dir;
  const std::string csv = dir + "/progress.csv", checkpoint = dir + "/checkpoint", policy = dir + "/policy";
  EVB_THROW_UNLESS(config.resume || !(Exists(csv) || Exists(checkpoint)),
                   dir << " already holds a run (progress.csv or checkpoint); resume it, or pick another --out");
  EVB_THROW_UNLESS(!Exists(policy) || Exists(checkpoint),
                   dir << " holds a finished run (policy, and no checkpoint to continue from); pick another --out");
  MakeDirs(dir);

  auto env = sim::MakeEnvironment(config.env);
  auto eval_env = sim::MakeEnvironment(config.env);
  rl::SacTrainerOptions options = config.trainer;
  options.csv_path = csv;
  options.eval_seed = config.seed + kEvalSeedOffset;
  rl::SacTrainer trainer(*env, *eval_env, rewards, options, config.seed);
  const int64_t per = options.steps_per_iteration;
  const int64_t iterations = (config.env_steps + per - 1) / per;

  LearnerRunResult result;
  if (config.resume && Exists(checkpoint)) {
    trainer.LoadCheckpoint(checkpoint);
    result.resumed = true;
    result.start_iteration = trainer.iteration();
    const size_t cut = rl::TrimCsvLog(csv, trainer.iteration());
    out << "resuming " << dir << " at iteration " << trainer.iteration() << " (" << trainer.total_steps()
        << " steps, " << trainer.buffer().size() << " transitions replayed)";
    if (cut > 0) out << "; cut " << cut << " log rows after it (not in the checkpoint)";
    out << std::endl;
  } else if (Exists(csv)) {
    // a log without a checkpoint is from a run that never reached one: start it again
    rl::TrimCsvLog(csv, 0);
  }
  if (!result.resumed && config.demo_obs.rows() > 0) {
    const int64_t n = trainer.AddDemonstrations(config.demo_obs, config.demo_act, config.demo_traj_len);
    out << "demonstration replay: " << n << " expert transitions "
        << (options.demo_share > 0 ? "in a buffer of their own, " + std::to_string(std::lround(100 * options.demo_share)) +
                                         "% of every minibatch"
                                   : std::string("in the replay buffer"))
        << std::endl;
  }
  const rl::SacOptions& so = options.sac;
  out << "learner: " << config.env << ", sac in process (hidden";
  for (int h : so.hidden) out << " " << h;
  out << ", batch " << so.batch_size << ", " << options.updates_per_step << " updates per step, gamma "
      << so.gamma << ", reward scale " << so.reward_scale << ", absorbing reward "
      << (options.log_reward_floor > 0 ? std::log(options.log_reward_floor) : so.absorbing_reward)
      << (options.log_reward_floor > 0 ? ", log reward floored at " + std::to_string(options.log_reward_floor)
                                       : "")
      << (options.smooth_reward_weight > 0
              ? ", smooth reward weight " + std::to_string(options.smooth_reward_weight) + " power " +
                    std::to_string(options.smooth_reward_power)
              : "")
      << (options.reward_cap < 1 ? ", reward capped at " + std::to_string(options.reward_cap) : "")
      << "), reward " << (rewards != nullptr ? rewards->name() : std::string("the true one (no imitation)"))
      << ", " << iterations << " iterations of " << per << " steps, out " << dir << std::endl;

  const auto start = std::chrono::steady_clock::now();
  try {
    while (trainer.iteration() < iterations) {
      const rl::SacIterationStats s = trainer.RunIteration();
      out << rl::SacTrainer::ProgressLine(s) << std::endl;
      if (trainer.iteration() % config.checkpoint_every == 0 && trainer.iteration() < iterations)
        trainer.SaveCheckpoint(checkpoint);
    }
  } catch (...) {
    trainer.SaveCheckpoint(checkpoint);
    throw;
  }
  // the final policy on its own (small), then the checkpoint unless asked to keep it
  ByteWriter w;
  trainer.sac().Save(w);
  WriteFileAtomically(policy, std::string(w.bytes().begin(), w.bytes().end()));
  if (config.drop_finished_checkpoint) {
    std::remove(checkpoint.c_str());
  } else {
    trainer.SaveCheckpoint(checkpoint);
  }
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.iterations = trainer.iteration();
  result.steps = trainer.total_steps();
  for (double s : rl::ReadCsvTable(csv).Numbers("seconds")) result.logged_seconds += s;
  result.final_return = TailReturn(csv, kTailFraction, &result.final_return_episodes);
  out << "learner: done, " << result.iterations << " iterations, " << result.steps << " steps, "
      << trainer.sac().updates() << " updates in " << std::fixed << std::setprecision(1) << result.wall_seconds
      << " s this session (" << std::setprecision(0)
      << static_cast<double>(result.steps) / std::max(1e-9, result.logged_seconds)
      << " steps/s over the logged iterations)" << std::endl;
  out << "learner: training return over the last 5% of steps " << std::setprecision(1) << result.final_return
      << " (" << result.final_return_episodes << " episodes)" << std::endl;
  if (config.eval_episodes > 0) {
    result.eval_returns = trainer.Evaluate(config.eval_episodes, config.seed + kEvalSeedOffset);
    rl::MeanStd(result.eval_returns, &result.eval_mean, &result.eval_std);
    out << "learner: evaluation, " << result.eval_returns.size()
        << " episodes with the mean action: true return " << std::setprecision(1) << result.eval_mean << " +- "
        << result.eval_std << std::endl;
  }
  return result;
}

LearnerRunResult RunOffPolicyImitation(const std::string& env, const std::string& dir, uint64_t seed,
                                       int64_t env_steps, int eval_episodes, const RewardModel& model,
                                       const RowMatrix& demo_obs, const RowMatrix& demo_act,
                                       int demo_traj_len, const OffPolicyImitationOptions& options,
                                       std::ostream& out, rl::RewardSource* rewards) {
  OffPolicyRunConfig c;
  c.trainer.demo_share = options.demo_share;
  c.trainer.reward_cap = options.reward_cap;
  c.trainer.log_reward_floor = options.log_reward_floor;
  c.trainer.smooth_reward_weight = options.smooth_reward_weight;
  c.trainer.smooth_reward_power = options.smooth_reward_power;
  c.demo_obs = demo_obs;
  c.demo_act = demo_act;
  c.demo_traj_len = demo_traj_len;
  c.env = env;
  c.dir = dir;
  c.seed = seed;
  c.env_steps = env_steps;
  c.eval_episodes = eval_episodes;
  c.resume = true;
  ModelRewardSource in_process(model.estimator().kind(), model);
  return RunOffPolicy(c, rewards != nullptr ? rewards : &in_process, out);
}

}  // namespace evb::learner
