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
#include "core/io/npy.h"
#include "core/model_file.h"
#include "core/registry.h"
#include "learning/imitation/commands.h"
#include "learning/imitation/server_process.h"
#include "learning/learner/learner_run.h"
#include "learning/learner/off_policy_run.h"
#include "learning/learner/rollout_pool.h"
#include "learning/rl/behavior_cloning.h"
#include "learning/rl/learner_factory.h"
#include "learning/rl/rollout.h"
#include "learning/sim/fidelity.h"
#include "learning/sim/locomotion.h"
#include "learning/workers/server_reward_source.h"
#include "protocol/endpoints.h"
#include "tools/cli/child_process.h"
#include "tools/cli/flags.h"
#include "tools/cli/json.h"
#include "tools/fit_flags.h"

namespace evb::imitation {

namespace {

constexpr const char* kAbout =
    "imitate: one imitation-learning run. Fits the support model (reward_fit's estimators and\n"
    "options; default evb, tau by reward_fit's default rule) on the expert demonstrations (default:\n"
    "the bundled four trajectories, data/ENV-v2.{observations,actions}.npy), starts a reward_server\n"
    "holding it (on a quiet port, or --lcm-url), and trains --algo (default trpo, method.md settings)\n"
    "from the learned reward only for at least --env-steps environment steps with --workers\n"
    "rollout_worker processes as the server's clients. --bc-epochs E pre-trains the policy by\n"
    "behaviour cloning on the demonstrations first; --env-steps 0 --bc-epochs E is behaviour cloning\n"
    "alone (no model, no server, no RL), evaluated the same way. DIR (default\n"
    "results/imitation/runs/ENV/LABEL/seedS, LABEL defaulting to the estimator) gets run.txt (the\n"
    "settings), model, fit.json, server.log, progress.csv (true return for evaluation only, learned\n"
    "reward, steps/s per iteration), checkpoint and, when finished, final.json. Run it again with the\n"
    "same options to resume after an interruption; a finished run is reported and left alone.";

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

// what makes the run: its directory holds one set of these
struct Settings {
  std::string env, method, algo, obs_path, act_path;
  FitConfig fit;
  int64_t env_steps = 1000000;
  int steps_per_iteration = 0;
  uint64_t seed = 1;
  int workers = 2;
  int bc_epochs = 0;
  bool demo_replay = false;  // --algo sac: the demonstrations in the replay buffer from the start
  double demo_share = 0;     // with demo_replay: their fixed share of every minibatch (0: none)
  bool executed_actions = false;  // the demonstrations' actions clipped to the environment's bounds
  double reward_cap = 1;          // --algo sac: the learner takes min(r, cap) / cap (1: r)
  double log_reward_floor = 0;    // --algo sac: the learner takes log(max(r, floor)) (0: r)
  double smooth_reward_weight = 0;     // --algo sac: (r + w r^k) / (1 + w) (0: r)
  double smooth_reward_power = rl::kDefaultSmoothRewardPower;  // its k
  // what a resumed run must repeat (the budget may grow; workers, paths and ports may change)
  std::string Describe() const {
    std::ostringstream s;
    s << "env " << env << "\nmethod " << method << "\nestimator " << fit.estimator << "\n";
    for (const auto& [k, v] : fit.options.values()) s << "option --" << k << " " << v << "\n";
    s << "tau_rule " << static_cast<int>(fit.tau_rule) << " tau " << fit.tau << " q " << fit.calibration_q
      << " r " << fit.calibration_r << "\ntraj_len " << fit.traj_len << "\nobs " << obs_path << "\nact "
      << act_path << "\nalgo " << algo << "\nsteps_per_iteration " << steps_per_iteration << "\nseed " << seed
      << "\nbc_epochs " << bc_epochs << "\n";
    if (demo_replay) s << "demo_replay 1\n";  // only when on: runs from before the flag still resume
    if (demo_share > 0) s << "demo_share " << demo_share << "\n";
    if (executed_actions) s << "executed_actions 1\n";
    if (reward_cap < 1) s << "reward_cap " << reward_cap << "\n";
    if (log_reward_floor > 0) s << "log_reward_floor " << log_reward_floor << "\n";
    if (smooth_reward_weight > 0)
      s << "smooth_reward_weight " << smooth_reward_weight << " power " << smooth_reward_power << "\n";
    return s.str();
  }
};

// the settings plus how this session runs (may change between sessions)
struct Options {
  Settings s;
  std::string dir, url_flag, server_bin, worker_bin, auth_key_file;
  // --algo sac: where the learner's rewards come from (the same numbers either way, so not part of
  // the run's identity): "model" in process, "server" through a reward_server of the run's own
  std::string sac_reward = "model";
  int eval_episodes = 10;
  int checkpoint_every = 10;
  long long fit_threads = 0;
};

void AddOptions(CLI::App& app, Options* o) {
  Settings& s = o->s;
  s.algo = "trpo";
  s.fit.estimator = "evb";
  app.add_option("--env", s.env, "the environment: Hopper, Walker2d or HalfCheetah")->required();
  app.add_option("--method", s.method, "the run's label (default: the estimator)");
  app.add_option("--estimator", s.fit.estimator, "one of evb, ij, ntk, kde, red")->capture_default_str();
  tools::AddTauOptions(app, &s.fit);
  app.add_option("--obs", s.obs_path, "expert observations .npy (default: data/ENV-v2.observations.npy)");
  app.add_option("--act", s.act_path, "expert actions .npy (default: data/ENV-v2.actions.npy)");
  app.add_option("--traj-len", s.fit.traj_len, "rows per expert trajectory")->capture_default_str();
  app.add_option("--algo", s.algo, "trpo, ppo or sac (off-policy, in process)")->capture_default_str();
  app.add_option("--env-steps", s.env_steps, "environment steps at least (0: behaviour cloning alone)")
      ->capture_default_str();
  app.add_option("--steps-per-iteration", s.steps_per_iteration, "0: the algorithm's default")
      ->capture_default_str();
  app.add_option("--seed", s.seed, "seeds the fit, the networks and the episodes")->capture_default_str();
  app.add_option("--workers", s.workers, "rollout_worker processes")->capture_default_str();
  app.add_option("--bc-epochs", s.bc_epochs, "behaviour-cloning epochs before RL")->capture_default_str();
  app.add_flag("--demo-replay", s.demo_replay,
               "with --algo sac: the demonstrations' transitions in the replay buffer from the start, with their "
               "learned reward (no behaviour-cloning loss)");
  app.add_option("--demo-share", s.demo_share,
                 "with --demo-replay: S in (0, 1) keeps the demonstrations apart and takes S of every minibatch from "
                 "them (0: they join the agent's buffer)")
      ->capture_default_str();
  app.add_flag("--executed-actions", s.executed_actions,
               "fit the reward, replay and clone the demonstrations with their actions clipped to the environment's "
               "action bounds: the controls the simulator executes (RED's experts' Gaussian actions exceed the "
               "bounds; the learner's actions never do)");
  app.add_option("--reward-cap", s.reward_cap,
                 "with --algo sac: C in (0, 1) makes the learner take min(r, C) / C, so that every transition whose "
                 "reward reaches C (e.g. the expert's held-out 0.9 quantile, --calibration-r) is worth 1 (1: r as "
                 "it is)")
      ->capture_default_str();
  app.add_option("--log-reward-floor", s.log_reward_floor,
                 "with --algo sac: F in (0, 1) makes the learner take log(max(r, F)), for r = exp(-tau Omega) the "
                 "dense -tau Omega clipped at log F, and gives the absorbing state log F (0: r as it is)")
      ->capture_default_str();
  app.add_option("--smooth-reward-weight", s.smooth_reward_weight,
                 "with --algo sac: W > 0 makes the learner take (r + W r^K) / (1 + W), K --smooth-reward-power: "
                 "r^K is the support reward at K times the model's tau, which still rises toward the support "
                 "where r is about 0 (applied before --reward-cap and --log-reward-floor; 0: r as it is)")
      ->capture_default_str();
  app.add_option("--smooth-reward-power", s.smooth_reward_power,
                 "K in (0, 1) of --smooth-reward-weight (0.152 = ln 0.9 / ln 0.5: from --calibration-r 0.5's "
                 "reward to the default calibration's)")
      ->capture_default_str();
  app.add_option("--out", o->dir, "the run's directory DIR");
  app.add_option("--lcm-url", o->url_flag, "the server's URL (default: a quiet port)");
  o->server_bin = SiblingProgram("reward_server");
  o->worker_bin = SiblingProgram("rollout_worker");
  app.add_option("--server-bin", o->server_bin, "the reward_server program")->capture_default_str();
  app.add_option("--worker-bin", o->worker_bin, "the rollout_worker program")->capture_default_str();
  app.add_option("--eval-episodes", o->eval_episodes, "episodes of the final policy's mean action")
      ->capture_default_str();
  app.add_option("--checkpoint-every", o->checkpoint_every, "iterations between checkpoints")
      ->capture_default_str();
  app.add_option("--fit-threads", o->fit_threads, "TBB threads for the fit (0: all cores)")->capture_default_str();
  app.add_option("--auth-key-file", o->auth_key_file, "seals the server's and the workers' traffic");
  app.add_option(
         "--sac-reward", o->sac_reward,
         "with --algo sac: model (scored in process) or server (through a reward_server the run starts, "
         "as for trpo; the same rewards bit for bit)")
      ->capture_default_str();
  tools::AllowEstimatorOptions(app);
}

// the defaults that depend on other options, and the checks
void Complete(const CLI::App& app, Options* o) {
  Settings& s = o->s;
  if (s.method.empty()) s.method = s.fit.estimator;
  if (s.obs_path.empty()) s.obs_path = "data/" + s.env + "-v2.observations.npy";
  if (s.act_path.empty()) s.act_path = "data/" + s.env + "-v2.actions.npy";
  if (o->dir.empty()) o->dir = "results/imitation/runs/" + s.env + "/" + s.method + "/seed" + std::to_string(s.seed);
  s.fit.seed = s.seed;
  s.fit.options = tools::EstimatorOptionsOf(app);
  MakeEstimator(s.fit.estimator, s.fit.options);  // unknown estimator or options fail here
  EVB_THROW_UNLESS(s.algo == "trpo" || s.algo == "ppo" || s.algo == "sac",
                   "--algo must be trpo, ppo or sac, got '" << s.algo << "'");
  EVB_THROW_UNLESS(!s.demo_replay || s.algo == "sac", "--demo-replay needs --algo sac (a replay buffer)");
  EVB_THROW_UNLESS(s.demo_share == 0 || s.demo_replay, "--demo-share needs --demo-replay");
  EVB_THROW_UNLESS(s.demo_share >= 0 && s.demo_share < 1, "--demo-share must be in [0, 1), got " << s.demo_share);
  EVB_THROW_UNLESS(s.reward_cap > 0 && s.reward_cap <= 1, "--reward-cap must be in (0, 1], got " << s.reward_cap);
  EVB_THROW_UNLESS(s.reward_cap == 1 || s.algo == "sac", "--reward-cap needs --algo sac");
  EVB_THROW_UNLESS(s.log_reward_floor >= 0 && s.log_reward_floor < 1,
                   "--log-reward-floor must be in [0, 1), got " << s.log_reward_floor);
  EVB_THROW_UNLESS(s.log_reward_floor == 0 || s.algo == "sac", "--log-reward-floor needs --algo sac");
  EVB_THROW_UNLESS(std::isfinite(s.smooth_reward_weight) && s.smooth_reward_weight >= 0,
                   "--smooth-reward-weight must be >= 0, got " << s.smooth_reward_weight);
  EVB_THROW_UNLESS(s.smooth_reward_weight == 0 || s.algo == "sac", "--smooth-reward-weight needs --algo sac");
  EVB_THROW_UNLESS(s.smooth_reward_power > 0 && s.smooth_reward_power < 1,
                   "--smooth-reward-power must be in (0, 1), got " << s.smooth_reward_power);
  EVB_THROW_UNLESS(s.algo != "sac" || s.bc_epochs == 0, "--algo sac learns from scratch: no --bc-epochs");
  EVB_THROW_UNLESS(o->sac_reward == "model" || o->sac_reward == "server",
                   "--sac-reward must be model or server, got '" << o->sac_reward << "'");
  EVB_THROW_UNLESS(o->sac_reward == "model" || s.algo == "sac", "--sac-reward needs --algo sac");
  EVB_THROW_UNLESS(s.env_steps >= 0, "--env-steps must be >= 0, got " << s.env_steps);
  EVB_THROW_UNLESS(
      s.env_steps > 0 || s.bc_epochs > 0,
      "--env-steps 0 (no RL) needs --bc-epochs E: behaviour cloning alone is the only training left");
  EVB_THROW_UNLESS(s.bc_epochs >= 0, "--bc-epochs must be >= 0, got " << s.bc_epochs);
  EVB_THROW_UNLESS(o->fit_threads >= 0, "--fit-threads must be >= 0, got " << o->fit_threads);
  EVB_THROW_UNLESS(s.method.find_first_of("/ ,\n") == std::string::npos && !s.method.empty(),
                   "--method must be a plain label (no '/', ',' or spaces), got '" << s.method << "'");
}

// the directory belongs to one set of settings; returns false when its run is finished
bool ClaimDirectory(const std::string& dir, const Settings& s, std::ostream& out) {
  learner::MakeDirs(dir);
  const std::string described = s.Describe();
  const std::string settings_path = dir + "/run.txt";
  if (Exists(settings_path)) {
    const std::string stored = ReadText(settings_path);
    EVB_THROW_UNLESS(stored == described, dir << " holds a run with other settings:\n"
                                              << stored << "this call asks for:\n"
                                              << described << "repeat the original options, or pass a new --out");
  } else {
    WriteFileAtomically(settings_path, described);
  }
  if (!Exists(dir + "/final.json")) return true;
  out << "imitate: " << dir << " is finished (final.json); nothing to do" << std::endl;
  return false;
}

// the expert rows, and their true return under the project's environment
struct Demonstrations {
  RowMatrix obs, act;
  std::unique_ptr<sim::Environment> env;
  std::vector<double> returns;
  double mean_return = 0, std_return = 0;
};

Demonstrations LoadDemonstrations(const Settings& s) {
  Demonstrations d;
  d.obs = ReadNpy(s.obs_path);
  d.act = ReadNpy(s.act_path);
  d.env = sim::MakeEnvironment(s.env);
  EVB_THROW_UNLESS(d.obs.cols() == d.env->obs_dim() && d.act.cols() == d.env->act_dim(),
                   s.obs_path << " and " << s.act_path << " are " << d.obs.cols() << " + " << d.act.cols()
                              << " wide; " << s.env << " needs " << d.env->obs_dim() << " + " << d.env->act_dim());
  // the expert's return with the actions as demonstrated (the control cost charges the action as
  // given, so clipping would raise it)
  d.returns = sim::MeasureFidelity(s.env, d.obs, d.act, s.fit.traj_len).returns;
  if (s.executed_actions) {
    const Eigen::VectorXd low = d.env->action_low(), high = d.env->action_high();
    for (Eigen::Index j = 0; j < d.act.cols(); ++j) d.act.col(j) = d.act.col(j).cwiseMax(low[j]).cwiseMin(high[j]);
  }
  rl::MeanStd(d.returns, &d.mean_return, &d.std_return);
  return d;
}

// --env-steps 0: behaviour cloning alone, the baseline without any reward
int CloneBehaviorOnly(const Options& o, const Demonstrations& d, std::ostream& out) {
  const Settings& s = o.s;
  const auto bc_start = std::chrono::steady_clock::now();
  rl::Agent agent =
      rl::MakeLearner(rl::DefaultLearnerSettings(s.algo), d.env->obs_dim(), d.env->act_dim(), s.seed).agent;
  rl::BcOptions bc;
  bc.epochs = s.bc_epochs;
  bc.seed = s.seed;
  const std::vector<double> loss = rl::BehaviorClone(agent, d.obs, d.act, bc).loss;
  const double bc_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - bc_start).count();
  const std::vector<double> returns =
      rl::EvaluateReturns(*d.env, agent, o.eval_episodes, s.seed + learner::kEvalSeedOffset);
  double mean = 0, sd = 0;
  rl::MeanStd(returns, &mean, &sd);
  cli::Json summary;
  summary["env"] = s.env;
  summary["method"] = s.method;
  summary["estimator"] = "none";
  summary["learner"] = "bc";
  summary["seed"] = s.seed;
  summary["bc_epochs"] = s.bc_epochs;
  summary["bc_loss"] = loss;
  summary["env_steps"] = 0;
  summary["iterations"] = 0;
  summary["final_return"] = std::nan("");
  summary["eval_return"] = mean;
  summary["eval_return_std"] = sd;
  summary["eval_returns"] = returns;
  summary["expert_return"] = d.mean_return;
  summary["expert_returns"] = d.returns;
  summary["fit_seconds"] = 0.0;
  summary["train_seconds"] = bc_seconds;
  summary["wall_seconds"] = bc_seconds;
  WriteFileAtomically(o.dir + "/final.json", cli::JsonLine(summary) + "\n");
  out << "imitate: " << s.env << " behaviour cloning alone (" << s.bc_epochs << " epochs, loss " << loss.front()
      << " -> " << loss.back() << "): evaluation " << std::fixed << std::setprecision(1) << mean << " +- " << sd
      << ", expert " << d.mean_return << "; wrote " << o.dir << "/final.json" << std::endl;
  return 0;
}

// the support model, fitted once (a resumed run reuses it) under the --fit-threads limit
RewardModel FitModelOnce(const Options& o, const Demonstrations& d, std::ostream& out) {
  const std::string model_path = o.dir + "/model", fit_json = o.dir + "/fit.json";
  if (Exists(model_path) && Exists(fit_json)) return LoadModel(model_path);
  const auto limit = cli::LimitThreads(o.fit_threads, "--fit-threads");
  const RewardModel model = FitRewardModel(
      d.obs, d.act, o.s.fit, [&](const std::string& line) { out << "imitate: fit: " << line << std::endl; });
  SaveModel(model_path, model);
  const ModelInfo& info = model.info();
  cli::Json j;
  j["estimator"] = model.estimator().kind();
  j["parameters"] = tools::DescriptionJson(model.estimator().Describe());
  j["rows"] = info.fit_rows;
  j["fit_seconds"] = info.fit_seconds;
  j["tau"] = model.transform().tau;
  j["reward_power"] = model.transform().power;
  j["tau_rule"] = info.tau_rule;
  j["held_out_reward_quantiles_10_50_90"] = info.held_out_reward_quantiles;
  j["in_sample_reward_quantiles_10_50_90"] = info.in_sample_reward_quantiles;
  WriteFileAtomically(fit_json, cli::JsonLine(j) + "\n");
  out << "imitate: fitted " << model.estimator().kind() << " on " << info.fit_rows << " rows in "
      << std::setprecision(3) << info.fit_seconds << " s, tau " << std::setprecision(6) << model.transform().tau
      << " (" << info.tau_rule << ")" << std::endl;
  return LoadModel(model_path);
}

// the learner run against the server: RunLearner's configuration for these settings
learner::LearnerRunConfig LearnerConfig(const Options& o, const Demonstrations& d, const std::string& url,
                                        const std::string& model_name) {
  const Settings& s = o.s;
  learner::LearnerRunConfig c;
  c.env = s.env;
  c.model = model_name;
  c.workers = s.workers;
  c.algo = s.algo;
  c.dir = o.dir;
  c.steps_per_iteration = s.steps_per_iteration;
  c.seed = s.seed;
  c.url = url;
  c.checkpoint_every = o.checkpoint_every;
  c.worker_bin = o.worker_bin;
  c.eval_episodes = o.eval_episodes;
  c.resume = true;
  c.auth_key_file = o.auth_key_file;
  const int per_iteration =
      s.steps_per_iteration > 0 ? s.steps_per_iteration : rl::DefaultLearnerSettings(s.algo).steps_per_batch();
  c.iterations = (s.env_steps + per_iteration - 1) / per_iteration;
  if (s.bc_epochs > 0) {
    c.bc_obs = d.obs;
    c.bc_act = d.act;
    c.bc.epochs = s.bc_epochs;
    c.bc.seed = s.seed;
  }
  return c;
}

// the summary: written last, so its presence means the run is whole
void WriteSummary(const Options& o, const Demonstrations& d, const RewardModel& model,
                  const learner::LearnerRunResult& r, double session_wall, std::ostream& out) {
  const Settings& s = o.s;
  const double fit_seconds = model.info().fit_seconds;
  cli::Json summary;
  summary["env"] = s.env;
  summary["method"] = s.method;
  summary["estimator"] = s.fit.estimator;
  summary["learner"] = s.algo;
  summary["seed"] = s.seed;
  summary["workers"] = s.workers;
  summary["bc_epochs"] = s.bc_epochs;
  summary["tau"] = model.transform().tau;
  summary["env_steps"] = r.steps;
  summary["iterations"] = r.iterations;
  summary["final_return"] = r.final_return;
  summary["final_return_episodes"] = r.final_return_episodes;
  summary["eval_return"] = r.eval_mean;
  summary["eval_return_std"] = r.eval_std;
  summary["eval_returns"] = r.eval_returns;
  summary["expert_return"] = d.mean_return;
  summary["expert_returns"] = d.returns;
  summary["fit_seconds"] = fit_seconds;
  summary["train_seconds"] = r.logged_seconds;
  summary["wall_seconds"] = fit_seconds + r.logged_seconds;
  summary["last_session_wall_seconds"] = session_wall;
  summary["steps_per_second"] = static_cast<double>(r.steps) / std::max(1e-9, r.logged_seconds);
  summary["worker_steps_per_second"] = r.worker_steps_per_second;
  summary["resumed"] = r.resumed ? 1 : 0;
  summary["rerequests"] = r.rerequests;
  WriteFileAtomically(o.dir + "/final.json", cli::JsonLine(summary) + "\n");
  out << "imitate: " << s.env << " " << s.method << " seed " << s.seed << ": final return " << std::fixed
      << std::setprecision(1) << r.final_return << ", evaluation " << r.eval_mean << " +- " << r.eval_std
      << ", expert " << d.mean_return << " (" << std::setprecision(1) << 100.0 * r.eval_mean / d.mean_return
      << "%); wrote " << o.dir << "/final.json" << std::endl;
}

// the run's own reward_server, on a quiet port unless --lcm-url names one, serving the run's model
struct OwnServer {
  OwnServer(const Options& o, const Demonstrations& demos, std::ostream& out)
      : url(o.url_flag.empty() ? PickQuietUrl(static_cast<uint64_t>(::getpid()) * 1000003u + o.s.seed)
                               : protocol::ResolveLcmUrl(o.url_flag)),
        model_name("imitate_" + o.s.method) {
    out << "imitate: starting reward_server on " << url << " (log " << o.dir << "/server.log)" << std::endl;
    process = std::make_unique<ServerProcess>(
        o.server_bin, model_name, o.dir + "/model", url, demos.env->obs_dim(), demos.env->act_dim(),
        o.dir + "/server.log", std::chrono::milliseconds(30000), o.auth_key_file);
  }
  // stops it (it drains), warning on err when it did not exit cleanly
  void Stop(const Options& o, std::ostream& err) {
    const int code = process->Stop();
    if (code != 0)
      err << "imitate: warning: reward_server exited with code " << code << " (see " << o.dir
          << "/server.log)\n";
  }
  const std::string url, model_name;
  std::unique_ptr<ServerProcess> process;
};

}  // namespace

int RunImitate(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "imitate");
  Options o;
  AddOptions(app, &o);
  return cli::RunTool(app, argc, argv, out, err, [&] {
    const auto wall_start = std::chrono::steady_clock::now();
    Complete(app, &o);
    if (!ClaimDirectory(o.dir, o.s, out)) return 0;
    const Demonstrations demos = LoadDemonstrations(o.s);
    if (o.s.env_steps == 0) return CloneBehaviorOnly(o, demos, out);
    const RewardModel model = FitModelOnce(o, demos, out);
    // the off-policy learner steps its environment itself (docs/learners.md) and scores with the
    // model in process, or through a server of its own: no workers
    if (o.s.algo == "sac") {
      std::unique_ptr<OwnServer> server;
      std::unique_ptr<rl::RewardSource> server_rewards;
      if (o.sac_reward == "server") {
        server = std::make_unique<OwnServer>(o, demos, out);
        server_rewards = workers::OpenServerRewardSource(server->url, server->model_name, o.auth_key_file);
      }
      const RowMatrix none;
      learner::OffPolicyImitationOptions sac;
      sac.demo_share = o.s.demo_share;
      sac.reward_cap = o.s.reward_cap;
      sac.log_reward_floor = o.s.log_reward_floor;
      sac.smooth_reward_weight = o.s.smooth_reward_weight;
      sac.smooth_reward_power = o.s.smooth_reward_power;
      const learner::LearnerRunResult r = learner::RunOffPolicyImitation(
          o.s.env, o.dir, o.s.seed, o.s.env_steps, o.eval_episodes, model, o.s.demo_replay ? demos.obs : none,
          o.s.demo_replay ? demos.act : none, o.s.fit.traj_len, sac, out, server_rewards.get());
      if (server) {
        server_rewards.reset();
        server->Stop(o, err);
      }
      WriteSummary(o, demos, model, r,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count(), out);
      return 0;
    }

    OwnServer server(o, demos, out);

    // the learner, as the server's client through the rollout workers
    learner::LearnerRunResult r;
    try {
      r = learner::RunLearner(LearnerConfig(o, demos, server.url, server.model_name), out, err);
    } catch (const learner::RolloutError& e) {
      err << "imitate: error: " << e.what() << " (checkpointed; run the same command again to resume)\n";
      return 3;
    }
    server.Stop(o, err);

    const double session_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    WriteSummary(o, demos, model, r, session_wall, out);
    return 0;
  });
}

}  // namespace evb::imitation
