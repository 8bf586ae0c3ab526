// imitate: one imitation-learning run end to end. Fits the support model on the expert
// demonstrations, serves it from its own reward_server, trains a policy from the learned reward
// with rollout workers as the server's clients, and writes the run's summary. Resumable.
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "core/base/check.h"
#include "core/fit.h"
#include "core/registry.h"
#include "learning/imitation/commands.h"
#include "learning/imitation/server_process.h"
#include "tools/cli/child_process.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "protocol/endpoints.h"
#include "learning/rl/behavior_cloning.h"
#include "learning/rl/ppo.h"
#include "learning/rl/rollout.h"
#include "learning/rl/trpo.h"
#include "learning/sim/fidelity.h"
#include "learning/sim/locomotion.h"
#include "tools/cli/args.h"
#include "learning/learner/learner_run.h"
#include "learning/learner/rollout_pool.h"

namespace evb::imitation {

namespace {

constexpr const char* kUsage =
    "usage: imitate --env ENV [--method LABEL] [--estimator {evb,ij,ntk,kde,red}] [estimator options]\n"
    "               [--tau X | --calibrate] [--calibration-q Q] [--calibration-r R]\n"
    "               [--obs O.npy --act A.npy] [--traj-len T] [--algo trpo|ppo] [--env-steps N]\n"
    "               [--steps-per-iteration S] [--seed S] [--workers N] [--bc-epochs E] [--out DIR]\n"
    "               [--lcm-url URL] [--server-bin PATH] [--worker-bin PATH] [--eval-episodes E]\n"
    "               [--checkpoint-every K] [--fit-threads N] [--auth-key-file PATH]\n"
    "one imitation-learning run: fits the support model (reward_fit's estimators and options; default\n"
    "evb, tau by reward_fit's default rule) on the expert demonstrations (default: the bundled four\n"
    "trajectories, data/ENV-v2.{observations,actions}.npy), starts a reward_server holding it (on a\n"
    "quiet port, or --lcm-url), and trains --algo (default trpo, method.md settings) from the learned\n"
    "reward only for at least --env-steps (default 1000000) environment steps with --workers (default\n"
    "2) rollout_worker processes as the server's clients. --bc-epochs E pre-trains the policy by\n"
    "behaviour cloning on the demonstrations first; --env-steps 0 --bc-epochs E is behaviour cloning\n"
    "alone (no model, no server, no RL), evaluated the same way. DIR (default "
    "results/imitation/runs/ENV/LABEL/seedS,\n"
    "LABEL defaulting to the estimator) gets run.txt (the settings), model, fit.json, server.log,\n"
    "progress.csv (true return for evaluation only, learned reward, steps/s per iteration), checkpoint\n"
    "and, when finished, final.json. Run it again with the same options to resume after an\n"
    "interruption; a finished run is reported and left alone.\n";

constexpr double kTailFraction = 0.05;

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Settings {
  std::string env, method, algo, obs_path, act_path;
  FitConfig fit;
  int64_t env_steps = 0;
  int steps_per_iteration = 0;
  uint64_t seed = 1;
  int workers = 2;
  int bc_epochs = 0;
  // what a resumed run must repeat (the budget may grow; workers, paths and ports may change)
  std::string Describe() const {
    std::ostringstream s;
    s << "env " << env << "\nmethod " << method << "\nestimator " << fit.estimator << "\n";
    for (const auto& [k, v] : fit.options.values()) s << "option --" << k << " " << v << "\n";
    s << "tau_rule " << static_cast<int>(fit.tau_rule) << " tau " << fit.tau << " q " << fit.calibration_q
      << " r " << fit.calibration_r << "\ntraj_len " << fit.traj_len << "\nobs " << obs_path << "\nact "
      << act_path << "\nalgo " << algo << "\nsteps_per_iteration " << steps_per_iteration << "\nseed " << seed
      << "\nbc_epochs " << bc_epochs << "\n";
    return s.str();
  }
};

}  // namespace

int RunImitate(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  return tools::RunTool("imitate", kUsage, argc, argv, out, err, [&](tools::Args& args) {
    const auto wall_start = std::chrono::steady_clock::now();
    Settings s;
    s.env = args.TakeRequired("env", "the environment: Hopper, Walker2d or HalfCheetah");
    s.fit.estimator = args.TakeString("estimator", "evb");
    s.method = args.TakeString("method", s.fit.estimator);
    s.obs_path = args.TakeString("obs", "data/" + s.env + "-v2.observations.npy");
    s.act_path = args.TakeString("act", "data/" + s.env + "-v2.actions.npy");
    s.fit.traj_len = static_cast<int>(args.TakeInt("traj-len", 1000));
    const bool calibrate = args.TakeFlag("calibrate");
    if (args.Has("tau")) {
      EVB_THROW_UNLESS(!calibrate, "--tau and --calibrate exclude each other");
      s.fit.tau_rule = TauRule::kFixed;
      s.fit.tau = args.TakeDouble("tau", 0.0);
      EVB_THROW_UNLESS(s.fit.tau > 0, "--tau must be positive, got " << s.fit.tau);
    } else if (calibrate) {
      s.fit.tau_rule = TauRule::kCalibrate;
    }
    s.fit.calibration_q = args.TakeDouble("calibration-q", s.fit.calibration_q);
    s.fit.calibration_r = args.TakeDouble("calibration-r", s.fit.calibration_r);
    s.algo = args.TakeString("algo", "trpo");
    s.env_steps = args.TakeInt("env-steps", 1000000);
    s.steps_per_iteration = static_cast<int>(args.TakeInt("steps-per-iteration", 0));
    s.seed = static_cast<uint64_t>(args.TakeInt("seed", 1));
    s.fit.seed = s.seed;
    s.workers = static_cast<int>(args.TakeInt("workers", 2));
    s.bc_epochs = static_cast<int>(args.TakeInt("bc-epochs", 0));
    const std::string dir = args.TakeString(
        "out", "results/imitation/runs/" + s.env + "/" + s.method + "/seed" + std::to_string(s.seed));
    const std::string url_flag = args.TakeString("lcm-url", "");
    const std::string server_bin = args.TakeString("server-bin", SiblingProgram("reward_server"));
    const std::string worker_bin = args.TakeString("worker-bin", SiblingProgram("rollout_worker"));
    const int eval_episodes = static_cast<int>(args.TakeInt("eval-episodes", 10));
    const int checkpoint_every = static_cast<int>(args.TakeInt("checkpoint-every", 10));
    const long long fit_threads = args.TakeInt("fit-threads", 0);
    const std::string auth_key_file = args.TakeString("auth-key-file", "");  // server and workers
    s.fit.options = args.TakeRestAsEstimatorOptions();
    MakeEstimator(s.fit.estimator, s.fit.options);  // unknown estimator or options fail here
    EVB_THROW_UNLESS(s.algo == "trpo" || s.algo == "ppo",
                     "--algo must be trpo or ppo, got '" << s.algo << "'");
    EVB_THROW_UNLESS(s.env_steps >= 0, "--env-steps must be >= 0, got " << s.env_steps);
    EVB_THROW_UNLESS(
        s.env_steps > 0 || s.bc_epochs > 0,
        "--env-steps 0 (no RL) needs --bc-epochs E: behaviour cloning alone is the only training left");
    EVB_THROW_UNLESS(s.bc_epochs >= 0, "--bc-epochs must be >= 0, got " << s.bc_epochs);
    EVB_THROW_UNLESS(fit_threads >= 0, "--fit-threads must be >= 0, got " << fit_threads);
    EVB_THROW_UNLESS(s.method.find_first_of("/ ,\n") == std::string::npos && !s.method.empty(),
                     "--method must be a plain label (no '/', ',' or spaces), got '" << s.method << "'");

    // the directory belongs to one set of settings
    learner::MakeDirs(dir);
    const std::string described = s.Describe();
    const std::string settings_path = dir + "/run.txt";
    if (Exists(settings_path)) {
      const std::string stored = ReadText(settings_path);
      EVB_THROW_UNLESS(stored == described, dir << " holds a run with other settings:\n"
                                                << stored << "this call asks for:\n"
                                                << described
                                                << "repeat the original options, or pass a new --out");
    } else {
      WriteFileAtomically(settings_path, described);
    }
    if (Exists(dir + "/final.json")) {
      out << "imitate: " << dir << " is finished (final.json); nothing to do" << std::endl;
      return 0;
    }

    // the expert rows, and their true return under the project's environment
    const RowMatrix obs = ReadNpy(s.obs_path);
    const RowMatrix act = ReadNpy(s.act_path);
    const auto env = sim::MakeEnvironment(s.env);
    EVB_THROW_UNLESS(obs.cols() == env->obs_dim() && act.cols() == env->act_dim(),
                     s.obs_path << " and " << s.act_path << " are " << obs.cols() << " + " << act.cols()
                                << " wide; " << s.env << " needs " << env->obs_dim() << " + "
                                << env->act_dim());
    const sim::FidelityReport replay = sim::MeasureFidelity(s.env, obs, act, s.fit.traj_len);
    double expert_return = 0, expert_std = 0;
    rl::MeanStd(replay.returns, &expert_return, &expert_std);

    // behaviour cloning alone (--env-steps 0): the baseline without any reward
    if (s.env_steps == 0) {
      const auto bc_start = std::chrono::steady_clock::now();
      rl::Agent agent = s.algo == "trpo"
                            ? rl::Agent::Make(env->obs_dim(), env->act_dim(), rl::PolicyOptions{},
                                              rl::ValueOptions{}, s.seed)
                            : rl::Agent::Make(env->obs_dim(), env->act_dim(), rl::PpoPolicyOptions(),
                                              rl::PpoValueOptions(), s.seed);
      rl::BcOptions bc;
      bc.epochs = s.bc_epochs;
      bc.seed = s.seed;
      const std::vector<double> loss = rl::BehaviorClone(agent, obs, act, bc).loss;
      const double bc_seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - bc_start).count();
      const std::vector<double> returns =
          rl::EvaluateReturns(*env, agent, eval_episodes, s.seed + learner::kEvalSeedOffset);
      double mean = 0, sd = 0;
      rl::MeanStd(returns, &mean, &sd);
      tools::JsonObject summary;
      summary.Add("env", s.env)
          .Add("method", s.method)
          .Add("estimator", "none")
          .Add("learner", "bc")
          .Add("seed", static_cast<long long>(s.seed))
          .Add("bc_epochs", s.bc_epochs)
          .Add("bc_loss", loss)
          .Add("env_steps", 0LL)
          .Add("iterations", 0LL)
          .Add("final_return", std::nan(""))
          .Add("eval_return", mean)
          .Add("eval_return_std", sd)
          .Add("eval_returns", returns)
          .Add("expert_return", expert_return)
          .Add("expert_returns", replay.returns)
          .Add("fit_seconds", 0.0)
          .Add("train_seconds", bc_seconds)
          .Add("wall_seconds", bc_seconds);
      WriteFileAtomically(dir + "/final.json", summary.str() + "\n");
      out << "imitate: " << s.env << " behaviour cloning alone (" << s.bc_epochs << " epochs, loss "
          << loss.front() << " -> " << loss.back() << "): evaluation " << std::fixed << std::setprecision(1)
          << mean << " +- " << sd << ", expert " << expert_return << "; wrote " << dir << "/final.json"
          << std::endl;
      return 0;
    }

    // the support model (fitted once; a resumed run reuses it)
    const std::string model_path = dir + "/model", fit_json = dir + "/fit.json";
    if (!Exists(model_path) || !Exists(fit_json)) {
      std::shared_ptr<void> limit;
      if (fit_threads > 0) {
        const std::string threads = std::to_string(fit_threads);
        const char* targv[] = {"imitate", "--threads", threads.c_str()};
        tools::Args thread_args(3, targv);
        limit = thread_args.TakeThreadLimit();
      }
      const RewardModel model = FitRewardModel(
          obs, act, s.fit, [&](const std::string& line) { out << "imitate: fit: " << line << std::endl; });
      SaveModel(model_path, model);
      const ModelInfo& info = model.info();
      tools::JsonObject j;
      j.Add("estimator", model.estimator().kind())
          .Add("parameters", model.estimator().Describe())
          .Add("rows", static_cast<long long>(info.fit_rows))
          .Add("fit_seconds", info.fit_seconds)
          .Add("tau", model.transform().tau)
          .Add("reward_power", model.transform().power)
          .Add("tau_rule", info.tau_rule)
          .Add("held_out_reward_quantiles_10_50_90", info.held_out_reward_quantiles)
          .Add("in_sample_reward_quantiles_10_50_90", info.in_sample_reward_quantiles);
      WriteFileAtomically(fit_json, j.str() + "\n");
      out << "imitate: fitted " << model.estimator().kind() << " on " << info.fit_rows << " rows in "
          << std::setprecision(3) << info.fit_seconds << " s, tau " << std::setprecision(6)
          << model.transform().tau << " (" << info.tau_rule << ")" << std::endl;
    }
    const RewardModel model = LoadModel(model_path);

    // the server, on its own quiet port unless told
    const std::string url = url_flag.empty()
                                ? PickQuietUrl(static_cast<uint64_t>(::getpid()) * 1000003u + s.seed)
                                : protocol::ResolveLcmUrl(url_flag);
    const std::string model_name = "imitate_" + s.method;
    out << "imitate: starting reward_server on " << url << " (log " << dir << "/server.log)" << std::endl;
    ServerProcess server(server_bin, model_name, model_path, url, env->obs_dim(), env->act_dim(),
                         dir + "/server.log", std::chrono::milliseconds(30000), auth_key_file);

    // the learner
    learner::LearnerRunConfig c;
    c.env = s.env;
    c.model = model_name;
    c.workers = s.workers;
    c.algo = s.algo;
    c.dir = dir;
    c.steps_per_iteration = s.steps_per_iteration;
    c.seed = s.seed;
    c.url = url;
    c.checkpoint_every = checkpoint_every;
    c.worker_bin = worker_bin;
    c.eval_episodes = eval_episodes;
    c.resume = true;
    c.auth_key_file = auth_key_file;
    const int per_iteration =
        s.steps_per_iteration > 0
            ? s.steps_per_iteration
            : (s.algo == "trpo" ? rl::TrpoOptions{}.steps_per_batch : rl::PpoOptions{}.steps_per_batch);
    c.iterations = (s.env_steps + per_iteration - 1) / per_iteration;
    if (s.bc_epochs > 0) {
      c.bc_obs = obs;
      c.bc_act = act;
      c.bc.epochs = s.bc_epochs;
      c.bc.seed = s.seed;
    }
    learner::LearnerRunResult r;
    try {
      r = learner::RunLearner(c, out, err);
    } catch (const learner::RolloutError& e) {
      err << "imitate: error: " << e.what() << " (checkpointed; run the same command again to resume)\n";
      return 3;
    }
    const int server_code = server.Stop();
    if (server_code != 0)
      err << "imitate: warning: reward_server exited with code " << server_code << " (see " << dir
          << "/server.log)\n";

    // the summary: written last, so its presence means the run is whole
    const double fit_seconds = model.info().fit_seconds, tau = model.transform().tau;
    const double session_wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    tools::JsonObject summary;
    summary.Add("env", s.env)
        .Add("method", s.method)
        .Add("estimator", s.fit.estimator)
        .Add("learner", s.algo)
        .Add("seed", static_cast<long long>(s.seed))
        .Add("workers", s.workers)
        .Add("bc_epochs", s.bc_epochs)
        .Add("tau", tau)
        .Add("env_steps", static_cast<long long>(r.steps))
        .Add("iterations", static_cast<long long>(r.iterations))
        .Add("final_return", r.final_return)
        .Add("final_return_episodes", r.final_return_episodes)
        .Add("eval_return", r.eval_mean)
        .Add("eval_return_std", r.eval_std)
        .Add("eval_returns", r.eval_returns)
        .Add("expert_return", expert_return)
        .Add("expert_returns", replay.returns)
        .Add("fit_seconds", fit_seconds)
        .Add("train_seconds", r.logged_seconds)
        .Add("wall_seconds", fit_seconds + r.logged_seconds)
        .Add("last_session_wall_seconds", session_wall)
        .Add("steps_per_second", static_cast<double>(r.steps) / std::max(1e-9, r.logged_seconds))
        .Add("worker_steps_per_second", r.worker_steps_per_second)
        .Add("resumed", r.resumed ? 1 : 0)
        .Add("rerequests", static_cast<long long>(r.rerequests));
    WriteFileAtomically(dir + "/final.json", summary.str() + "\n");
    out << "imitate: " << s.env << " " << s.method << " seed " << s.seed << ": final return " << std::fixed
        << std::setprecision(1) << r.final_return << ", evaluation " << r.eval_mean << " +- " << r.eval_std
        << ", expert " << expert_return << " (" << std::setprecision(1) << 100.0 * r.eval_mean / expert_return
        << "%); wrote " << dir << "/final.json" << std::endl;
    return 0;
  });
}

}  // namespace evb::imitation
