// train_expert: trains a policy on an environment's true reward, resumably, and evaluates it.
#include <sstream>

#include "core/base/check.h"
#include "learning/experts/commands.h"
#include "learning/experts/expert_training.h"
#include "tools/cli/flags.h"
#include "tools/cli/json.h"

namespace evb::experts {

namespace {

constexpr const char* kAbout =
    "train_expert ENV: trains on ENV's true reward (Hopper, Walker2d, HalfCheetah); DIR (default results/experts/ENV)\n"
    "gets progress.csv, checkpoint, and at the end expert.actor and final.json. Started again with\n"
    "the same DIR it resumes from the checkpoint (the settings must match; --steps may grow).\n"
    "--select-every K evaluates the mean action every K iterations on seeds of its own and makes the\n"
    "best of those policies the expert (the last one is kept as last.actor).";

std::vector<int> ParseWidths(const std::string& text) {
  std::vector<int> widths;
  std::stringstream s(text);
  for (std::string cell; std::getline(s, cell, ',');) {
    size_t used = 0;
    int w = 0;
    try {
      w = std::stoi(cell, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    EVB_THROW_UNLESS(used == cell.size() && used > 0,
                     "--hidden takes widths separated by commas, e.g. 64,64; got '" << text << "'");
    widths.push_back(w);
  }
  return widths;
}

}  // namespace

int RunTrainExpert(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(kAbout, "train_expert");
  ExpertSettings s;
  std::string hidden = "64,64", dir;
  bool no_anneal = false, json = false;
  long long threads = 0;
  app.add_option("ENV", s.env, "the environment: Hopper, Walker2d or HalfCheetah (first)");
  app.add_option("--algo", s.algo, "ppo or trpo")->capture_default_str();
  app.add_option("--steps", s.steps, "environment step budget")->capture_default_str();
  app.add_option("--seed", s.seed, "seeds the networks, the updates and the rollouts")->capture_default_str();
  CLI::Option* batch = app.add_option("--batch", s.batch, "steps per iteration (default: 2048 PPO, 1024 TRPO)");
  app.add_option("--hidden", hidden, "hidden layer widths, comma-separated")->capture_default_str();
  app.add_option("--lr", s.learning_rate, "PPO's Adam step size")->capture_default_str();
  app.add_flag("--no-anneal", no_anneal, "keep PPO's learning rate constant");
  app.add_option("--reward-scale", s.reward_scale, "the learner sees this times the true reward")
      ->capture_default_str();
  app.add_option("--init-log-std", s.init_log_std, "the policy's initial log std")->capture_default_str();
  app.add_option("--target-kl", s.target_kl, "PPO: stop an update's epochs past this KL (0: never)")
      ->capture_default_str();
  app.add_option("--checkpoint-every", s.checkpoint_every, "iterations between checkpoints")->capture_default_str();
  app.add_option("--eval-episodes", s.eval_episodes, "final evaluation episodes")->capture_default_str();
  app.add_option("--select-every", s.select_every, "evaluate for selection every K iterations (0: off)")
      ->capture_default_str();
  app.add_option("--select-episodes", s.select_episodes, "episodes per selection")->capture_default_str();
  app.add_option("--out", dir, "the run's directory DIR (default results/experts/ENV)");
  cli::AddThreadsOption(app, &threads);
  app.add_flag("--json", json, "print the result as one JSON line");
  return cli::RunTool(app, argc, argv, out, err, [&] {
    EVB_THROW_UNLESS(!s.env.empty(), "missing ENV (Hopper, Walker2d or HalfCheetah) as the first argument");
    if (batch->count() == 0 && s.algo == "trpo") s.batch = 1024;
    s.hidden = ParseWidths(hidden);
    s.anneal = !no_anneal;
    if (dir.empty()) dir = "results/experts/" + s.env;
    const std::shared_ptr<void> thread_limit = cli::LimitThreads(threads);

    const ExpertResult r = TrainExpert(s, dir, &out);
    if (json) {
      cli::Json j;
      j["env"] = s.env;
      j["steps"] = r.steps;
      j["iterations"] = r.iterations;
      j["resumed"] = r.resumed;
      j["already_done"] = r.already_done;
      j["deterministic_mean"] = r.deterministic.mean;
      j["deterministic_std"] = r.deterministic.std;
      j["stochastic_mean"] = r.stochastic.mean;
      j["stochastic_std"] = r.stochastic.std;
      j["selected"] = r.selected;
      j["selected_iteration"] = r.selected_iteration;
      out << cli::JsonLine(j) << "\n";
    }
    return 0;
  });
}

}  // namespace evb::experts
