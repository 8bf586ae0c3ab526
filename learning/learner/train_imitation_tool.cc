// train_imitation: the learner. Drives N rollout workers over LCM (spawned here by default),
// trains TRPO or PPO on reward_server's learned reward, logs progress, CSV and checkpoints.
#include <cmath>

#include "core/base/check.h"
#include "tools/cli/child_process.h"
#include "core/io/npy.h"
#include "protocol/endpoints.h"
#include "tools/cli/args.h"
#include "learning/learner/commands.h"
#include "learning/learner/learner_run.h"
#include "learning/learner/rollout_pool.h"

namespace evb::learner {

namespace {
constexpr const char* kUsage =
    "usage: train_imitation --env ENV --model NAME --workers N [--iterations I] [--algo trpo|ppo]\n"
    "                       [--out DIR] [--resume] [--spawn-workers | --no-spawn] [--steps N] [--seed S]\n"
    "                       [--lcm-url URL] [--checkpoint-every K] [--deadline-ms MS]\n"
    "                       [--reward-deadline-ms MS] [--rerequest-ms MS] [--server-timeout-ms MS]\n"
    "                       [--worker-bin PATH] [--eval-episodes E] [--auth-key-file PATH]\n"
    "trains a policy for ENV (Hopper, Walker2d, HalfCheetah) on the learned reward of reward_server's\n"
    "model NAME (the server must be running: its status is awaited for --server-timeout-ms, default\n"
    "3000). Each iteration (default 100; TRPO, method.md settings) collects --steps (default: 1024\n"
    "for TRPO, 2048 for PPO) split over N rollout workers; by default N rollout_worker processes are\n"
    "spawned here (logs in DIR/workers/) and stopped at the end; --no-spawn uses workers started\n"
    "elsewhere with --worker-id 0..N-1 and the same --lcm-url. DIR (default results/imitation/ENV)\n"
    "gets progress.csv and checkpoint (every K iterations, default 10), and at the end final.json with\n"
    "the true return of E (default 10) episodes of the final policy's mean action. A DIR that holds a\n"
    "run is refused unless --resume, which continues from its checkpoint up to I iterations (a larger\n"
    "I extends a finished run).\n";

}  // namespace

int RunTrainImitation(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return tools::RunTool("train_imitation", kUsage, argc, argv, out, err, [&](tools::Args& args) {
    LearnerRunConfig c;
    c.env = args.TakeRequired("env", "the environment: Hopper, Walker2d or HalfCheetah");
    c.model = args.TakeRequired("model", "the reward_server model of the learned reward");
    c.workers = static_cast<int>(std::stoll(args.TakeRequired("workers", "how many rollout workers")));
    c.iterations = args.TakeInt("iterations", 100);
    c.algo = args.TakeString("algo", "trpo");
    c.dir = args.TakeString("out", "results/imitation/" + c.env);
    c.resume = args.TakeFlag("resume");
    const bool spawn_flag = args.TakeFlag("spawn-workers");
    const bool no_spawn = args.TakeFlag("no-spawn");
    c.spawn_workers = !no_spawn;
    c.steps_per_iteration = static_cast<int>(args.TakeInt("steps", 0));
    c.seed = static_cast<uint64_t>(args.TakeInt("seed", 1));
    c.url = protocol::ResolveLcmUrl(args.TakeString("lcm-url", ""));
    c.checkpoint_every = static_cast<int>(args.TakeInt("checkpoint-every", 10));
    c.deadline = std::chrono::milliseconds(args.TakeInt("deadline-ms", 120000));
    c.reward_deadline = std::chrono::milliseconds(args.TakeInt("reward-deadline-ms", 30000));
    c.rerequest = std::chrono::milliseconds(args.TakeInt("rerequest-ms", 1000));
    c.server_timeout = std::chrono::milliseconds(args.TakeInt("server-timeout-ms", 3000));
    c.worker_bin = args.TakeString("worker-bin", SiblingProgram("rollout_worker"));
    c.eval_episodes = static_cast<int>(args.TakeInt("eval-episodes", 10));
    c.auth_key_file = args.TakeString("auth-key-file", "");  // for the spawned workers (docs/security.md)
    args.RejectRest("train_imitation");
    EVB_THROW_UNLESS(!(spawn_flag && no_spawn), "--spawn-workers and --no-spawn exclude each other");

    LearnerRunResult r;
    try {
      r = RunLearner(c, out, err);
    } catch (const RolloutError& e) {
      err << "train_imitation: error: " << e.what() << " (checkpointed; --resume continues)\n";
      return 3;
    }
    tools::JsonObject summary;
    summary.Add("env", c.env).Add("model", c.model).Add("algo", c.algo).Add("workers", c.workers);
    summary.Add("iterations", static_cast<long long>(r.iterations))
        .Add("steps", static_cast<long long>(r.steps))
        .Add("wall_seconds", r.wall_seconds)
        .Add("logged_seconds", r.logged_seconds)
        .Add("resumed", r.resumed)
        .Add("worker_steps_per_second", r.worker_steps_per_second)
        .Add("rerequests", static_cast<long long>(r.rerequests))
        .Add("final_return", r.final_return)
        .Add("final_return_episodes", r.final_return_episodes);
    if (c.eval_episodes > 0)
      summary.Add("eval_episodes", c.eval_episodes)
          .Add("eval_true_return_mean", r.eval_mean)
          .Add("eval_true_return_std", r.eval_std)
          .Add("eval_true_returns", r.eval_returns);
    WriteFileAtomically(c.dir + "/final.json", summary.str() + "\n");
    return 0;
  });
}

}  // namespace evb::learner
