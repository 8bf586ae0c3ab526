// train_imitation: the learner. Drives N rollout workers over LCM (spawned here by default),
// trains TRPO or PPO on reward_server's learned reward, logs progress, CSV and checkpoints.
#include <cmath>

#include "core/base/check.h"
#include "tools/cli/child_process.h"
#include "core/io/npy.h"
#include "protocol/endpoints.h"
#include "tools/cli/flags.h"
#include "tools/cli/json.h"
#include "learning/learner/commands.h"
#include "learning/learner/learner_run.h"
#include "learning/learner/rollout_pool.h"

namespace evb::learner {

namespace {
constexpr const char* kAbout =
    "train_imitation: trains a policy for ENV (Hopper, Walker2d, HalfCheetah) on the learned reward of reward_server's\n"
    "model NAME (the server must be running: its status is awaited for --server-timeout-ms, default\n"
    "3000). Each iteration (default 100; TRPO, method.md settings) collects --steps (default: 1024\n"
    "for TRPO, 2048 for PPO) split over N rollout workers; by default N rollout_worker processes are\n"
    "spawned here (logs in DIR/workers/) and stopped at the end; --no-spawn uses workers started\n"
    "elsewhere with --worker-id 0..N-1 and the same --lcm-url. DIR (default results/imitation/ENV)\n"
    "gets progress.csv and checkpoint (every K iterations, default 10), and at the end final.json with\n"
    "the true return of E (default 10) episodes of the final policy's mean action. A DIR that holds a\n"
    "run is refused unless --resume, which continues from its checkpoint up to I iterations (a larger\n"
    "I extends a finished run). With --shards the workers get their rewards from the shard that serves\n"
    "NAME (deploy/README.md, \"Sharding\").";

}  // namespace

int RunTrainImitation(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "train_imitation");
  LearnerRunConfig c;
  bool spawn_flag = false, no_spawn = false;
  long long deadline_ms = 120000, reward_deadline_ms = 30000, rerequest_ms = 1000, server_timeout_ms = 3000;
  app.add_option("--env", c.env, "the environment: Hopper, Walker2d or HalfCheetah")->required();
  app.add_option("--model", c.model, "the reward_server model of the learned reward")->required();
  app.add_option("--workers", c.workers, "how many rollout workers")->required();
  app.add_option("--iterations", c.iterations, "the run's iterations (I)")->capture_default_str();
  app.add_option("--algo", c.algo, "trpo or ppo")->capture_default_str();
  app.add_option("--out", c.dir, "the run's directory (default results/imitation/ENV)");
  app.add_flag("--resume", c.resume, "continue DIR's run from its checkpoint");
  app.add_flag("--spawn-workers", spawn_flag, "spawn the workers here (the default)");
  app.add_flag("--no-spawn", no_spawn, "use workers started elsewhere");
  app.add_option("--steps", c.steps_per_iteration, "steps per iteration (0: the algorithm's default)")
      ->capture_default_str();
  app.add_option("--seed", c.seed, "seeds the networks and the episodes")->capture_default_str();
  app.add_option("--lcm-url", c.url, "reward_server's URL (default: LCM_DEFAULT_URL, else the host-only default)");
  app.add_option("--checkpoint-every", c.checkpoint_every, "iterations between checkpoints")->capture_default_str();
  app.add_option("--deadline-ms", deadline_ms, "one iteration's collection")->capture_default_str();
  app.add_option("--reward-deadline-ms", reward_deadline_ms, "a worker's reward requests")->capture_default_str();
  app.add_option("--rerequest-ms", rerequest_ms, "re-publication of a missing worker's update")
      ->capture_default_str();
  app.add_option("--server-timeout-ms", server_timeout_ms, "waiting for the server's status at start")
      ->capture_default_str();
  c.worker_bin = SiblingProgram("rollout_worker");
  app.add_option("--worker-bin", c.worker_bin, "the rollout_worker program to spawn")->capture_default_str();
  app.add_option("--eval-episodes", c.eval_episodes, "episodes of the final policy's mean action (E)")
      ->capture_default_str();
  app.add_option("--auth-key-file", c.auth_key_file, "for the spawned workers (docs/security.md)");
  app.add_option("--shards", c.shards,
                 "reward servers, comma-separated, each REQUEST_URL or REQUEST_URL|REPLY_URL: the workers score on "
                 "NAME's shard, --lcm-url then only places the rollout traffic");
  app.add_option("--shard-by", c.shard_by, "model or client")->capture_default_str();
  return cli::RunTool(app, argc, argv, out, err, [&] {
    EVB_THROW_UNLESS(!(spawn_flag && no_spawn), "--spawn-workers and --no-spawn exclude each other");
    c.spawn_workers = !no_spawn;
    if (c.dir.empty()) c.dir = "results/imitation/" + c.env;
    c.url = protocol::ResolveLcmUrl(c.url);
    c.deadline = std::chrono::milliseconds(deadline_ms);
    c.reward_deadline = std::chrono::milliseconds(reward_deadline_ms);
    c.rerequest = std::chrono::milliseconds(rerequest_ms);
    c.server_timeout = std::chrono::milliseconds(server_timeout_ms);

    LearnerRunResult r;
    try {
      r = RunLearner(c, out, err);
    } catch (const RolloutError& e) {
      err << "train_imitation: error: " << e.what() << " (checkpointed; --resume continues)\n";
      return 3;
    }
    cli::Json summary;
    summary["env"] = c.env;
    summary["model"] = c.model;
    summary["algo"] = c.algo;
    summary["workers"] = c.workers;
    summary["iterations"] = r.iterations;
    summary["steps"] = r.steps;
    summary["wall_seconds"] = r.wall_seconds;
    summary["logged_seconds"] = r.logged_seconds;
    summary["resumed"] = r.resumed ? 1 : 0;
    summary["worker_steps_per_second"] = r.worker_steps_per_second;
    summary["rerequests"] = r.rerequests;
    summary["final_return"] = r.final_return;
    summary["final_return_episodes"] = r.final_return_episodes;
    if (c.eval_episodes > 0) {
      summary["eval_episodes"] = c.eval_episodes;
      summary["eval_true_return_mean"] = r.eval_mean;
      summary["eval_true_return_std"] = r.eval_std;
      summary["eval_true_returns"] = r.eval_returns;
    }
    WriteFileAtomically(c.dir + "/final.json", cli::JsonLine(summary) + "\n");
    return 0;
  });
}

}  // namespace evb::learner
