// train_imitation: the learner. Drives N rollout workers over LCM (spawned here by default),
// trains TRPO or PPO on reward_server's learned reward, logs progress, CSV and checkpoints.
#include <sys/stat.h>

#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/check.h"
#include "io/npy.h"
#include "protocol/endpoints.h"
#include "rl/ppo.h"
#include "rl/trainer.h"
#include "rl/trpo.h"
#include "sim/locomotion.h"
#include "tools/args.h"
#include "workers/commands.h"
#include "workers/rollout_pool.h"
#include "workers/rollout_worker.h"
#include "workers/server_check.h"
#include "workers/worker_process.h"

namespace evb::workers {

namespace {
constexpr const char* kUsage =
    "usage: train_imitation --env ENV --model NAME --workers N [--iterations I] [--algo trpo|ppo]\n"
    "                       [--out DIR] [--spawn-workers | --no-spawn] [--steps N] [--seed S]\n"
    "                       [--lcm-url URL] [--checkpoint-every K] [--deadline-ms MS]\n"
    "                       [--reward-deadline-ms MS] [--rerequest-ms MS] [--server-timeout-ms MS]\n"
    "                       [--worker-bin PATH] [--eval-episodes E]\n"
    "trains a policy for ENV (Hopper, Walker2d, HalfCheetah) on the learned reward of reward_server's\n"
    "model NAME (the server must be running: its status is awaited for --server-timeout-ms, default\n"
    "3000). Each iteration (default 100; TRPO, method.md settings) collects --steps (default: 1024\n"
    "for TRPO, 2048 for PPO) split over N rollout workers; by default N rollout_worker processes are\n"
    "spawned here (logs in DIR/workers/) and stopped at the end; --no-spawn uses workers started\n"
    "elsewhere with --worker-id 0..N-1 and the same --lcm-url. DIR (default results/imitation/ENV)\n"
    "gets progress.csv and checkpoint, and at the end final.json with the true return of E (default 10)\n"
    "episodes of the final policy's mean action; DIR must not hold a run already.\n";

constexpr uint64_t kEvalSeedOffset = 1'000'000;  // evaluation resets never reuse training seeds

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

void MakeDirs(const std::string& dir) {
  for (size_t at = 1; at <= dir.size(); ++at) {
    if (at != dir.size() && dir[at] != '/') continue;
    const std::string prefix = dir.substr(0, at);
    if (!Exists(prefix))
      EVB_THROW_UNLESS(::mkdir(prefix.c_str(), 0755) == 0 || Exists(prefix), "cannot create " << prefix);
  }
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
}  // namespace

int RunTrainImitation(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return tools::RunTool("train_imitation", kUsage, argc, argv, out, err, [&](tools::Args& args) {
    const std::string env_name = args.TakeRequired("env", "the environment: Hopper, Walker2d or HalfCheetah");
    const std::string model = args.TakeRequired("model", "the reward_server model of the learned reward");
    const int workers =
        static_cast<int>(std::stoll(args.TakeRequired("workers", "how many rollout workers")));
    const long long iterations = args.TakeInt("iterations", 100);
    const std::string algo = args.TakeString("algo", "trpo");
    const std::string dir = args.TakeString("out", "results/imitation/" + env_name);
    const bool spawn_flag = args.TakeFlag("spawn-workers");
    const bool no_spawn = args.TakeFlag("no-spawn");
    const long long steps_flag = args.TakeInt("steps", 0);
    const auto seed = static_cast<uint64_t>(args.TakeInt("seed", 1));
    const std::string url = protocol::ResolveLcmUrl(args.TakeString("lcm-url", ""));
    const long long checkpoint_every = args.TakeInt("checkpoint-every", 10);
    const long long deadline_ms = args.TakeInt("deadline-ms", 120000);
    const long long reward_deadline_ms = args.TakeInt("reward-deadline-ms", 30000);
    const long long rerequest_ms = args.TakeInt("rerequest-ms", 1000);
    const long long server_timeout_ms = args.TakeInt("server-timeout-ms", 3000);
    const std::string worker_bin = args.TakeString("worker-bin", SiblingProgram("rollout_worker"));
    const long long eval_episodes = args.TakeInt("eval-episodes", 10);
    args.RejectRest("train_imitation");
    EVB_THROW_UNLESS(!(spawn_flag && no_spawn), "--spawn-workers and --no-spawn exclude each other");
    EVB_THROW_UNLESS(workers >= 1 && workers <= 256, "--workers must be in [1, 256], got " << workers);
    EVB_THROW_UNLESS(iterations >= 1, "--iterations must be >= 1, got " << iterations);
    EVB_THROW_UNLESS(eval_episodes >= 0, "--eval-episodes must be >= 0, got " << eval_episodes);
    EVB_THROW_UNLESS(algo == "trpo" || algo == "ppo", "--algo must be trpo or ppo, got '" << algo << "'");
    EVB_THROW_UNLESS(steps_flag >= 0 && steps_flag <= (1 << 22),
                     "--steps must be in [1, 4194304], got " << steps_flag);
    EVB_THROW_UNLESS(
        deadline_ms > 0 && reward_deadline_ms > 0 && rerequest_ms > 0 && server_timeout_ms > 0,
        "--deadline-ms, --reward-deadline-ms, --rerequest-ms and --server-timeout-ms must be positive");

    // the learner: an environment for its shape, the agent, the updater
    auto env = sim::MakeEnvironment(env_name);
    std::unique_ptr<rl::PolicyUpdater> updater;
    rl::Agent agent;
    if (algo == "trpo") {
      updater = std::make_unique<rl::TrpoUpdater>();
      agent = rl::Agent::Make(env->obs_dim(), env->act_dim(), rl::PolicyOptions{}, rl::ValueOptions{}, seed);
    } else {
      updater = std::make_unique<rl::PpoUpdater>();
      agent = rl::Agent::Make(env->obs_dim(), env->act_dim(), rl::PpoPolicyOptions(), rl::PpoValueOptions(),
                              seed);
    }
    const int steps =
        steps_flag > 0 ? static_cast<int>(steps_flag) : updater->rollout_settings().steps_per_batch;
    EVB_THROW_UNLESS(steps >= workers,
                     steps << " steps per iteration cannot be split over " << workers << " workers");

    // the reward server must be up before anything is spawned
    const evblcm::server_status status =
        WaitForRewardServer(protocol::ReplyUrlFor(url), protocol::kDefaultStatusChannel, model,
                            env->obs_dim(), env->act_dim(), std::chrono::milliseconds(server_timeout_ms));
    const std::string csv = dir + "/progress.csv", checkpoint = dir + "/checkpoint";
    EVB_THROW_UNLESS(!Exists(csv) && !Exists(checkpoint) && !Exists(dir + "/final.json"),
                     dir << " already holds a run (progress.csv, checkpoint or final.json); pick another "
                            "--out or remove it");
    MakeDirs(dir);
    rl::TrainerOptions options;
    options.csv_path = csv;
    options.checkpoint_path = checkpoint;
    options.checkpoint_every = static_cast<int>(checkpoint_every);
    rl::Trainer trainer(*env, std::move(agent), std::move(updater), seed, options);

    // the pool, and the workers (spawned here unless --no-spawn)
    const RolloutUrls urls = RolloutUrlsFor(url);
    auto policy_lcm = std::make_shared<lcm::LCM>(urls.policy_url);
    EVB_THROW_UNLESS(policy_lcm->good(), protocol::LcmOpenError(urls.policy_url) << " for policy updates");
    auto batch_lcm = std::make_shared<lcm::LCM>(urls.batch_url);
    EVB_THROW_UNLESS(batch_lcm->good(), protocol::LcmOpenError(urls.batch_url) << " for rollout batches");
    PoolConfig pool_config;
    pool_config.env = env_name;
    pool_config.model = model;
    pool_config.num_workers = static_cast<int>(workers);
    pool_config.total_steps = steps;
    pool_config.seed = seed;
    pool_config.deadline = std::chrono::milliseconds(deadline_ms);
    pool_config.reward_deadline = std::chrono::milliseconds(reward_deadline_ms);
    pool_config.rerequest_interval = std::chrono::milliseconds(rerequest_ms);
    RolloutPool pool(policy_lcm, batch_lcm, pool_config, &err);
    std::vector<std::unique_ptr<WorkerProcess>> spawned;
    if (!no_spawn) {
      MakeDirs(dir + "/workers");
      for (int k = 0; k < workers; ++k)
        spawned.push_back(std::make_unique<WorkerProcess>(
            std::vector<std::string>{worker_bin, "--env", env_name, "--model", model, "--worker-id",
                                     std::to_string(k), "--lcm-url", url, "--threads", "1", "--deadline-ms",
                                     std::to_string(reward_deadline_ms)},
            dir + "/workers/worker_" + std::to_string(k) + ".log"));
    }
    // a spawned worker that exits ends the run at once, not at the collection deadline
    if (!spawned.empty())
      pool.set_pump([&](std::chrono::milliseconds wait) {
        batch_lcm->handleTimeout(static_cast<int>(wait.count()));
        for (size_t k = 0; k < spawned.size(); ++k)
          if (!spawned[k]->Running())
            throw RolloutError("rollout_worker " + std::to_string(k) + " (pid " +
                               std::to_string(spawned[k]->pid()) + ") exited with code " +
                               std::to_string(spawned[k]->Stop()) + "; see " + dir + "/workers/worker_" +
                               std::to_string(k) + ".log");
      });
    out << "train_imitation: " << env_name << ", " << algo << ", model " << model << " on reward_server "
        << status.server_id << ", " << workers << " worker" << (workers > 1 ? "s" : "")
        << (no_spawn ? " (started elsewhere)" : " (spawned)") << ", " << steps
        << " steps per iteration, learner " << pool.config().learner_id << ", out " << dir << std::endl;

    // iterations: collect through the workers, learn, log, checkpoint
    const auto start = std::chrono::steady_clock::now();
    double worker_rate_sum = 0;
    int64_t worker_rate_count = 0;
    try {
      while (trainer.iteration() < iterations) {
        Collection c = pool.Collect(trainer.agent(), trainer.iteration() + 1);
        const rl::IterationStats s = trainer.LearnFromBatch(std::move(c.batch), c.seconds);
        for (const auto& r : c.reports) {
          worker_rate_sum += r.steps / std::max(1e-9, r.collect_seconds + r.score_seconds);
          ++worker_rate_count;
        }
        out << Progress(s, c) << std::endl;
        if (checkpoint_every > 0 && trainer.iteration() % checkpoint_every == 0)
          trainer.SaveCheckpoint(checkpoint);
      }
    } catch (const RolloutError& e) {
      err << "train_imitation: error: " << e.what() << "\n";
      trainer.SaveCheckpoint(checkpoint);
      return 3;
    }
    trainer.SaveCheckpoint(checkpoint);
    for (auto& p : spawned) p->Stop();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double per_worker = worker_rate_sum / static_cast<double>(std::max<int64_t>(1, worker_rate_count));
    const PoolCounters pc = pool.counters();
    out << "train_imitation: done, " << trainer.iteration() << " iterations, " << trainer.total_steps()
        << " steps in " << std::fixed << std::setprecision(1) << wall << " s (" << std::setprecision(0)
        << trainer.total_steps() / std::max(1e-9, wall)
        << " steps/s overall; per worker through reward_server " << per_worker << " steps/s); re-requests "
        << pc.republished << ", discarded: stale " << pc.stale << ", duplicate " << pc.duplicates
        << ", invalid " << pc.invalid << ", undecodable " << pc.decode_errors << std::endl;

    // the true return of the final policy's mean action, on reset seeds training never used
    tools::JsonObject summary;
    summary.Add("env", env_name)
        .Add("model", model)
        .Add("algo", algo)
        .Add("workers", static_cast<int>(workers));
    summary.Add("iterations", static_cast<long long>(trainer.iteration()))
        .Add("steps", static_cast<long long>(trainer.total_steps()))
        .Add("wall_seconds", wall)
        .Add("worker_steps_per_second", per_worker)
        .Add("rerequests", static_cast<long long>(pc.republished));
    if (eval_episodes > 0) {
      const std::vector<double> returns =
          rl::EvaluateReturns(*env, trainer.agent(), static_cast<int>(eval_episodes), seed + kEvalSeedOffset);
      double mean = 0, var = 0;
      for (double r : returns) mean += r / static_cast<double>(returns.size());
      for (double r : returns) var += (r - mean) * (r - mean) / static_cast<double>(returns.size());
      out << "train_imitation: evaluation, " << returns.size()
          << " episodes with the mean action: true return " << std::setprecision(1) << mean << " +- "
          << std::sqrt(var) << std::endl;
      summary.Add("eval_episodes", static_cast<int>(eval_episodes))
          .Add("eval_true_return_mean", mean)
          .Add("eval_true_return_std", std::sqrt(var))
          .Add("eval_true_returns", returns);
    }
    WriteFileAtomically(dir + "/final.json", summary.str() + "\n");
    return 0;
  });
}

}  // namespace evb::workers
