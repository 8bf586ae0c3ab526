// train_expert: trains a policy on an environment's true reward, resumably, and evaluates it.
#include <sstream>

#include "core/base/check.h"
#include "learning/experts/commands.h"
#include "learning/experts/expert_training.h"
#include "tools/cli/args.h"

namespace evb::experts {

namespace {

constexpr const char* kUsage =
    "usage: train_expert ENV [--algo ppo|trpo] [--steps N] [--seed S] [--out DIR] [--threads N]\n"
    "                    [--batch N] [--hidden 64,64] [--lr X] [--no-anneal] [--reward-scale X]\n"
    "                    [--init-log-std X] [--target-kl X]\n"
    "                    [--checkpoint-every K] [--eval-episodes E] [--select-every K]\n"
    "                    [--select-episodes E] [--json]\n"
    "trains on ENV's true reward (Hopper, Walker2d, HalfCheetah); DIR (default results/experts/ENV)\n"
    "gets progress.csv, checkpoint, and at the end expert.actor and final.json. Started again with\n"
    "the same DIR it resumes from the checkpoint (the settings must match; --steps may grow).\n"
    "--select-every K evaluates the mean action every K iterations on seeds of its own and makes the\n"
    "best of those policies the expert (the last one is kept as last.actor).\n";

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
  // the environment comes first, as a positional argument
  EVB_DEMAND(argc >= 1);
  std::vector<const char*> rest = {argv[0]};
  std::string env;
  if (argc >= 2 && std::string(argv[1]).rfind("--", 0) != 0) {
    env = argv[1];
    for (int i = 2; i < argc; ++i) rest.push_back(argv[i]);
  } else {
    for (int i = 1; i < argc; ++i) rest.push_back(argv[i]);
  }
  return tools::RunTool(
      "train_expert", kUsage, static_cast<int>(rest.size()), rest.data(), out, err, [&](tools::Args& args) {
        EVB_THROW_UNLESS(!env.empty(), "missing ENV (Hopper, Walker2d or HalfCheetah) as the first argument");
        ExpertSettings s;
        s.env = env;
        s.algo = args.TakeString("algo", s.algo);
        s.steps = args.TakeInt("steps", s.steps);
        s.seed = static_cast<uint64_t>(args.TakeInt("seed", static_cast<long long>(s.seed)));
        s.batch = static_cast<int>(args.TakeInt("batch", s.algo == "trpo" ? 1024 : s.batch));
        s.hidden = ParseWidths(args.TakeString("hidden", "64,64"));
        s.learning_rate = args.TakeDouble("lr", s.learning_rate);
        s.anneal = !args.TakeFlag("no-anneal");
        s.reward_scale = args.TakeDouble("reward-scale", s.reward_scale);
        s.init_log_std = args.TakeDouble("init-log-std", s.init_log_std);
        s.target_kl = args.TakeDouble("target-kl", s.target_kl);
        s.checkpoint_every = static_cast<int>(args.TakeInt("checkpoint-every", s.checkpoint_every));
        s.eval_episodes = static_cast<int>(args.TakeInt("eval-episodes", s.eval_episodes));
        s.select_every = static_cast<int>(args.TakeInt("select-every", s.select_every));
        s.select_episodes = static_cast<int>(args.TakeInt("select-episodes", s.select_episodes));
        const std::string dir = args.TakeString("out", "results/experts/" + env);
        const bool json = args.TakeFlag("json");
        const std::shared_ptr<void> threads = args.TakeThreadLimit();
        args.RejectRest("train_expert");

        const ExpertResult r = TrainExpert(s, dir, &out);
        if (json) {
          tools::JsonObject j;
          j.Add("env", s.env)
              .Add("steps", static_cast<long long>(r.steps))
              .Add("iterations", static_cast<long long>(r.iterations))
              .AddRaw("resumed", r.resumed ? "true" : "false")
              .AddRaw("already_done", r.already_done ? "true" : "false")
              .Add("deterministic_mean", r.deterministic.mean)
              .Add("deterministic_std", r.deterministic.std)
              .Add("stochastic_mean", r.stochastic.mean)
              .Add("stochastic_std", r.stochastic.std)
              .AddRaw("selected", r.selected ? "true" : "false")
              .Add("selected_iteration", static_cast<long long>(r.selected_iteration));
          out << j.str() << "\n";
        }
        return 0;
      });
}

}  // namespace evb::experts
