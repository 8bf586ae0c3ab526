#include "learning/learner/learner_run.h"

#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>

#include "core/base/check.h"
#include "tools/cli/child_process.h"
#include "protocol/endpoints.h"
#include "protocol/shards.h"
#include "learning/rl/csv_log.h"
#include "learning/rl/learner_factory.h"
#include "learning/rl/trainer.h"
#include "learning/sim/locomotion.h"
#include "learning/learner/rollout_pool.h"
#include "learning/learner/server_check.h"

namespace evb::learner {

namespace {

constexpr double kTailFraction = 0.05;  // final_return: the last 5% of the steps

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

// the progress line: the trainer's, then how collection went
std::string Progress(const rl::IterationStats& s, const Collection& c) {
  double through = 0, env_only = 0;
  for (const auto& r : c.reports) {
    through += r.steps / std::max(1e-9, r.collect_seconds + r.score_seconds);
    env_only += r.env_steps_per_second;
  }
  const double n = std::max<size_t>(1, c.reports.size());
  std::ostringstream out;
  out << rl::Trainer::ProgressLine(s) << std::fixed << std::setprecision(3) << "  collect " << c.seconds
      << " s" << std::setprecision(0) << "  worker steps/s " << through / n << " (env " << env_only / n << ")"
      << "  rerequests " << c.rerequests;
  return out.str();
}

void Validate(const LearnerRunConfig& c) {
  EVB_THROW_UNLESS(c.workers >= 1 && c.workers <= 256, "--workers must be in [1, 256], got " << c.workers);
  EVB_THROW_UNLESS(c.iterations >= 1, "--iterations must be >= 1, got " << c.iterations);
  EVB_THROW_UNLESS(c.eval_episodes >= 0, "--eval-episodes must be >= 0, got " << c.eval_episodes);
  EVB_THROW_UNLESS(c.algo == "trpo" || c.algo == "ppo", "--algo must be trpo or ppo, got '" << c.algo << "'");
  EVB_THROW_UNLESS(c.steps_per_iteration >= 0 && c.steps_per_iteration <= (1 << 22),
                   "--steps must be in [1, 4194304], got " << c.steps_per_iteration);
  EVB_THROW_UNLESS(c.checkpoint_every >= 0, "--checkpoint-every must be >= 0, got " << c.checkpoint_every);
  EVB_THROW_UNLESS(
      c.deadline.count() > 0 && c.reward_deadline.count() > 0 && c.rerequest.count() > 0 &&
          c.server_timeout.count() > 0,
      "--deadline-ms, --reward-deadline-ms, --rerequest-ms and --server-timeout-ms must be positive");
  EVB_THROW_UNLESS(!c.dir.empty(), "the run needs an output directory (--out)");
  if (!c.shards.empty()) protocol::ShardMap::Parse(c.shards, c.shard_by);  // names a bad list before anything starts
  EVB_THROW_UNLESS(c.bc_obs.rows() == c.bc_act.rows(),
                   "behaviour cloning: " << c.bc_obs.rows() << " observation rows but " << c.bc_act.rows()
                                         << " action rows");
}


void CheckBehaviorCloningRows(const LearnerRunConfig& config, const sim::Environment& env) {
  if (config.bc_obs.rows() == 0) return;
  EVB_THROW_UNLESS(config.bc_obs.cols() == env.obs_dim() && config.bc_act.cols() == env.act_dim(),
                   "behaviour cloning rows are " << config.bc_obs.cols() << " + " << config.bc_act.cols()
                                                 << " wide, " << config.env << " needs " << env.obs_dim() << " + "
                                                 << env.act_dim());
}

// the trainer on a fresh learner, in a directory that may hold a run only when resuming
std::unique_ptr<rl::Trainer> MakeTrainer(const LearnerRunConfig& config, const rl::LearnerSettings& settings,
                                         sim::Environment& env) {
  const std::string& dir = config.dir;
  rl::Learner learner = rl::MakeLearner(settings, env.obs_dim(), env.act_dim(), config.seed);
  const std::string csv = dir + "/progress.csv", checkpoint = dir + "/checkpoint";
  EVB_THROW_UNLESS(
      config.resume || !(Exists(csv) || Exists(checkpoint)),
      dir << " already holds a run (progress.csv or checkpoint); resume it with --resume, or pick "
             "another --out");
  MakeDirs(dir);
  rl::TrainerOptions options;
  options.csv_path = csv;
  options.checkpoint_path = checkpoint;
  options.checkpoint_every = config.checkpoint_every;
  return std::make_unique<rl::Trainer>(env, std::move(learner.agent), std::move(learner.updater), config.seed,
                                       options);
}

// from the checkpoint when resuming; else from the start, behaviour-cloned when asked
void ResumeOrPretrain(const LearnerRunConfig& config, rl::Trainer& trainer, LearnerRunResult* result,
                      std::ostream& out) {
  const std::string csv = config.dir + "/progress.csv", checkpoint = config.dir + "/checkpoint";
  if (config.resume && Exists(checkpoint)) {
    trainer.LoadCheckpoint(checkpoint);
    result->resumed = true;
    result->start_iteration = trainer.iteration();
    const size_t cut = rl::TrimCsvLog(csv, trainer.iteration());
    out << "resuming " << config.dir << " at iteration " << trainer.iteration() << " (" << trainer.total_steps()
        << " steps)";
    if (cut > 0) out << "; cut " << cut << " log rows after it (not in the checkpoint)";
    out << std::endl;
    return;
  }
  // a log without a checkpoint is from a run that never reached one: start it again
  if (Exists(csv)) rl::TrimCsvLog(csv, 0);
  if (config.bc_obs.rows() == 0) return;
  const auto bc_start = std::chrono::steady_clock::now();
  result->bc_loss = rl::BehaviorClone(trainer.mutable_agent(), config.bc_obs, config.bc_act, config.bc).loss;
  out << "behaviour cloning: " << config.bc_obs.rows() << " expert rows, " << config.bc.epochs << " epochs, loss "
      << std::setprecision(4) << result->bc_loss.front() << " -> " << result->bc_loss.back() << " in "
      << std::setprecision(3)
      << std::chrono::duration<double>(std::chrono::steady_clock::now() - bc_start).count() << " s" << std::endl;
}

// the pool's two LCM links: policy updates out, rollout batches in
struct RolloutLinks {
  std::shared_ptr<lcm::LCM> policy, batch;
};

RolloutLinks OpenRolloutLinks(const std::string& url) {
  const workers::RolloutUrls urls = workers::RolloutUrlsFor(url);
  RolloutLinks links{std::make_shared<lcm::LCM>(urls.policy_url), std::make_shared<lcm::LCM>(urls.batch_url)};
  EVB_THROW_UNLESS(links.policy->good(), protocol::LcmOpenError(urls.policy_url) << " for policy updates");
  EVB_THROW_UNLESS(links.batch->good(), protocol::LcmOpenError(urls.batch_url) << " for rollout batches");
  return links;
}

PoolConfig PoolConfigFor(const LearnerRunConfig& config, int steps) {
  PoolConfig pool;
  pool.env = config.env;
  pool.model = config.model;
  pool.num_workers = config.workers;
  pool.total_steps = steps;
  pool.seed = config.seed;
  pool.deadline = config.deadline;
  pool.reward_deadline = config.reward_deadline;
  pool.rerequest_interval = config.rerequest;
  // the workers get the same key file: it seals the rollout traffic as well as the reward traffic
  if (!config.auth_key_file.empty())
    pool.auth_key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(config.auth_key_file));
  return pool;
}

std::string WorkerLog(const LearnerRunConfig& config, size_t k) {
  return config.dir + "/workers/worker_" + std::to_string(k) + ".log";
}

std::vector<std::unique_ptr<ChildProcess>> SpawnWorkers(const LearnerRunConfig& config) {
  std::vector<std::unique_ptr<ChildProcess>> spawned;
  if (!config.spawn_workers) return spawned;
  MakeDirs(config.dir + "/workers");
  for (int k = 0; k < config.workers; ++k) {
    std::vector<std::string> argv{config.worker_bin, "--env",     config.env,        "--model",
                                  config.model,      "--worker-id", std::to_string(k), "--lcm-url",
                                  config.url,        "--threads", "1",               "--deadline-ms",
                                  std::to_string(config.reward_deadline.count())};
    if (!config.auth_key_file.empty()) argv.insert(argv.end(), {"--auth-key-file", config.auth_key_file});
    if (!config.shards.empty()) argv.insert(argv.end(), {"--shards", config.shards, "--shard-by", config.shard_by});
    spawned.push_back(std::make_unique<ChildProcess>(argv, WorkerLog(config, static_cast<size_t>(k))));
  }
  return spawned;
}

// a spawned worker that exits ends the run at once, not at the collection deadline
void WatchWorkers(const LearnerRunConfig& config, RolloutPool& pool, lcm::LCM& batch_lcm,
                  std::vector<std::unique_ptr<ChildProcess>>& spawned) {
  if (spawned.empty()) return;
  pool.set_pump([&config, &batch_lcm, &spawned](std::chrono::milliseconds wait) {
    batch_lcm.handleTimeout(static_cast<int>(wait.count()));
    for (size_t k = 0; k < spawned.size(); ++k)
      if (!spawned[k]->Running())
        throw RolloutError("rollout_worker " + std::to_string(k) + " (pid " + std::to_string(spawned[k]->pid()) +
                           ") exited with code " + std::to_string(spawned[k]->Stop()) + "; see " +
                           WorkerLog(config, k));
  });
}

// iterations: collect through the workers, learn, log, checkpoint (also when collection fails);
// returns the mean worker steps/s through reward_server
double Train(const LearnerRunConfig& config, rl::Trainer& trainer, RolloutPool& pool, std::ostream& out) {
  const std::string checkpoint = config.dir + "/checkpoint";
  double worker_rate_sum = 0;
  int64_t worker_rate_count = 0;
  try {
    while (trainer.iteration() < config.iterations) {
      Collection c = pool.Collect(trainer.agent(), trainer.iteration() + 1);
      const rl::IterationStats s = trainer.LearnFromBatch(std::move(c.batch), c.seconds);
      for (const auto& r : c.reports) {
        worker_rate_sum += r.steps / std::max(1e-9, r.collect_seconds + r.score_seconds);
        ++worker_rate_count;
      }
      out << Progress(s, c) << std::endl;
      if (config.checkpoint_every > 0 && trainer.iteration() % config.checkpoint_every == 0)
        trainer.SaveCheckpoint(checkpoint);
    }
  } catch (const RolloutError&) {
    trainer.SaveCheckpoint(checkpoint);
    throw;
  }
  trainer.SaveCheckpoint(checkpoint);
  return worker_rate_sum / static_cast<double>(std::max<int64_t>(1, worker_rate_count));
}

// what the log says about the whole run (all sessions), and the closing lines
void Summarize(const LearnerRunConfig& config, const rl::Trainer& trainer, const PoolCounters& pc,
               LearnerRunResult* result, std::ostream& out) {
  const std::string csv = config.dir + "/progress.csv";
  result->iterations = trainer.iteration();
  result->steps = trainer.total_steps();
  for (double s : rl::ReadCsvTable(csv).Numbers("seconds")) result->logged_seconds += s;
  result->final_return = TailReturn(csv, kTailFraction, &result->final_return_episodes);
  result->rerequests = pc.republished;
  out << "learner: done, " << trainer.iteration() << " iterations, " << trainer.total_steps() << " steps in "
      << std::fixed << std::setprecision(1) << result->wall_seconds << " s this session (" << std::setprecision(0)
      << static_cast<double>(trainer.total_steps()) / std::max(1e-9, result->logged_seconds)
      << " steps/s over the logged iterations; per worker through reward_server "
      << result->worker_steps_per_second << " steps/s); re-requests " << pc.republished << ", discarded: stale "
      << pc.stale << ", duplicate " << pc.duplicates << ", invalid " << pc.invalid << ", undecodable "
      << pc.decode_errors << ", refused by authentication " << pc.auth_rejected << std::endl;
  out << "learner: training return over the last 5% of steps " << std::setprecision(1) << result->final_return
      << " (" << result->final_return_episodes << " episodes)" << std::endl;
}

// the true return of the final policy's mean action, on reset seeds training never used
void Evaluate(const LearnerRunConfig& config, sim::Environment& env, const rl::Trainer& trainer,
              LearnerRunResult* result, std::ostream& out) {
  if (config.eval_episodes <= 0) return;
  result->eval_returns =
      rl::EvaluateReturns(env, trainer.agent(), config.eval_episodes, config.seed + kEvalSeedOffset);
  rl::MeanStd(result->eval_returns, &result->eval_mean, &result->eval_std);
  out << "learner: evaluation, " << result->eval_returns.size() << " episodes with the mean action: true return "
      << std::setprecision(1) << result->eval_mean << " +- " << result->eval_std << std::endl;
}

}  // namespace

void MakeDirs(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  EVB_THROW_UNLESS(!ec && std::filesystem::is_directory(dir),
                   "cannot create the directory " << dir << ": " << ec.message());
}

double TailReturn(const std::string& progress_csv, double fraction, int* episodes) {
  const rl::CsvTable log = rl::ReadCsvTable(progress_csv);
  *episodes = 0;
  if (log.rows.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> steps = log.Numbers("total_steps");
  const std::vector<double> count = log.Numbers("episodes");
  const std::vector<double> mean = log.Numbers("mean_true_return");
  const double from = (1.0 - fraction) * steps.back();
  double sum = 0, n = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    if (steps[i] <= from || !(count[i] > 0) || std::isnan(mean[i])) continue;
    sum += mean[i] * count[i];
    n += count[i];
  }
  *episodes = static_cast<int>(n);
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

// waits for the status of every server a worker may score on (the one at config.url, the
// model's shard, or every shard when placing by client) and returns their ids, comma-separated
std::string AwaitRewardServers(const LearnerRunConfig& config, const sim::Environment& env) {
  const std::shared_ptr<const protocol::AuthKey> key =
      config.auth_key_file.empty()
          ? nullptr
          : std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(config.auth_key_file));
  const auto await = [&](const std::string& reply_url) {
    return WaitForRewardServer(reply_url, protocol::kDefaultStatusChannel, config.model, env.obs_dim(),
                               env.act_dim(), config.server_timeout, key)
        .server_id;
  };
  if (config.shards.empty()) return await(protocol::ReplyUrlFor(config.url));
  const protocol::ShardMap map = protocol::ShardMap::Parse(config.shards, config.shard_by);
  std::vector<size_t> used;
  if (map.by() == protocol::ShardBy::kModel) {
    used.push_back(map.ShardOf(config.model));
  } else {
    for (size_t k = 0; k < map.size(); ++k) used.push_back(k);
  }
  std::string ids;
  for (const size_t k : used) {
    const std::string reply_url = map.reply_url(k).empty() ? protocol::ReplyUrlFor(map.urls()[k]) : map.reply_url(k);
    try {
      if (!ids.empty()) ids += ",";
      ids += await(reply_url);
    } catch (const InputError& e) {
      EVB_THROW_UNLESS(false, "shard " << k << " of " << map.size() << " (" << map.urls()[k] << "): " << e.what());
    }
  }
  return ids;
}

LearnerRunResult RunLearner(const LearnerRunConfig& config, std::ostream& out, std::ostream& err) {
  Validate(config);
  // the learner: an environment for its shape, the algorithm's settings
  auto env = sim::MakeEnvironment(config.env);
  const rl::LearnerSettings settings = rl::DefaultLearnerSettings(config.algo);
  const int steps = config.steps_per_iteration > 0 ? config.steps_per_iteration : settings.steps_per_batch();
  EVB_THROW_UNLESS(steps >= config.workers,
                   steps << " steps per iteration cannot be split over " << config.workers << " workers");
  CheckBehaviorCloningRows(config, *env);
  // the reward servers the workers use must be up before anything is spawned
  const std::string servers = AwaitRewardServers(config, *env);
  std::unique_ptr<rl::Trainer> trainer = MakeTrainer(config, settings, *env);
  LearnerRunResult result;
  ResumeOrPretrain(config, *trainer, &result, out);

  // the pool, and the workers (spawned here unless told not to)
  const RolloutLinks links = OpenRolloutLinks(config.url);
  RolloutPool pool(links.policy, links.batch, PoolConfigFor(config, steps), &err);
  std::vector<std::unique_ptr<ChildProcess>> spawned = SpawnWorkers(config);
  WatchWorkers(config, pool, *links.batch, spawned);
  out << "learner: " << config.env << ", " << config.algo << ", model " << config.model << " on reward_server "
      << servers << ", " << config.workers << " worker" << (config.workers > 1 ? "s" : "")
      << (config.spawn_workers ? " (spawned)" : " (started elsewhere)") << ", " << steps
      << " steps per iteration, " << config.iterations << " iterations, learner " << pool.config().learner_id
      << ", out " << config.dir << std::endl;

  const auto start = std::chrono::steady_clock::now();
  result.worker_steps_per_second = Train(config, *trainer, pool, out);
  for (auto& p : spawned) p->Stop();
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Summarize(config, *trainer, pool.counters(), &result, out);
  Evaluate(config, *env, *trainer, &result, out);
  return result;
}

}  // namespace evb::learner
