// train_sac: the off-policy learner on its own. Trains SAC in process on ENV from a fitted
// support model's reward (--model-file, as imitate writes it) or, to check the learner, from the
// environment's true reward; logs progress.csv, checkpoints, resumes.
#include <CLI/CLI.hpp>

#include <iomanip>
#include <memory>
#include <sstream>

#include "core/base/check.h"
#include "core/io/npy.h"
#include "core/model_file.h"
#include "learning/learner/model_reward_source.h"
#include "learning/learner/off_policy_run.h"
#include "learning/learner/train_sac_tool.h"
#include "tools/cli/flags.h"
#include "tools/cli/json.h"

namespace evb::learner {

namespace {

std::vector<int> ParseWidths(const std::string& text) {
  std::vector<int> widths;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    size_t used = 0;
    int w = 0;
    try {
      w = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    EVB_THROW_UNLESS(used == item.size() && w >= 1 && w <= 4096,
                     "--hidden takes widths in [1, 4096] separated by commas, got '" << text << "'");
    widths.push_back(w);
  }
  EVB_THROW_UNLESS(!widths.empty(), "--hidden needs at least one width");
  return widths;
}

}  // namespace

int RunTrainSac(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app("trains SAC (float32, in process) on ENV from a fitted support model's reward "
               "(--model-file) or the true reward; DIR gets progress.csv (true return for evaluation "
               "only), checkpoint, policy and final.json; --resume continues a run",
               "train_sac");
  OffPolicyRunConfig c;
  rl::SacTrainerOptions& t = c.trainer;
  std::string model_file, hidden;
  for (int w : t.sac.hidden) hidden += (hidden.empty() ? "" : ",") + std::to_string(w);
  app.add_option("--env", c.env, "the environment: Hopper, Walker2d or HalfCheetah")->required();
  app.add_option("--out", c.dir, "the run's directory")->required();
  app.add_option("--model-file", model_file, "a fitted model (reward_fit, imitate); none: the true reward");
  app.add_option("--seed", c.seed, "seed of networks, exploration and episodes")->capture_default_str();
  app.add_option("--env-steps", c.env_steps, "environment steps of the run")->capture_default_str();
  app.add_option("--hidden", hidden, "hidden widths of actor and critics, comma-separated")->capture_default_str();
  app.add_option("--batch", t.sac.batch_size, "minibatch rows per update")->capture_default_str();
  app.add_option("--updates-per-step", t.updates_per_step, "update-to-data ratio")->capture_default_str();
  app.add_option("--random-steps", t.random_steps, "uniformly random actions first")->capture_default_str();
  app.add_option("--gamma", t.sac.gamma, "discount")->capture_default_str();
  app.add_option("--reward-scale", t.sac.reward_scale, "critic reward multiplier")->capture_default_str();
  app.add_option("--absorbing-reward", t.sac.absorbing_reward, "reward of the absorbing state after a termination")
      ->capture_default_str();
  app.add_option("--log-reward-floor", t.log_reward_floor,
                 "0: the reward as is; F > 0: log(max(r, F)), the absorbing state log F")
      ->capture_default_str();
  app.add_option("--reward-cap", t.reward_cap,
                 "1: the reward as is; C in (0, 1): min(r, C) / C, every transition at or above C worth 1")
      ->capture_default_str();
  app.add_option("--smooth-reward-weight", t.smooth_reward_weight,
                 "0: the reward as is; W > 0: (r + W r^K) / (1 + W), r^K a smoother support reward")
      ->capture_default_str();
  app.add_option("--smooth-reward-power", t.smooth_reward_power,
                 "K in (0, 1) of --smooth-reward-weight (0.152: the default calibration's reward from "
                 "--calibration-r 0.5's)")
      ->capture_default_str();
  app.add_option("--lr", t.sac.actor_lr, "Adam step of actor and critics")->capture_default_str();
  app.add_option("--checkpoint-every", c.checkpoint_every, "iterations (1000 steps) between checkpoints")
      ->capture_default_str();
  app.add_option("--eval-every", t.eval_every, "iterations between evaluations (0: none)")->capture_default_str();
  app.add_option("--eval-episodes", c.eval_episodes, "final evaluation episodes")->capture_default_str();
  app.add_flag("--resume", c.resume, "continue the run in --out from its checkpoint");
  std::string demo_obs, demo_act;
  app.add_option("--demo-obs", demo_obs, "demonstration replay: the expert's observations (.npy; with --demo-act)");
  app.add_option("--demo-act", demo_act, "demonstration replay: the expert's actions (.npy)");
  app.add_option("--demo-traj-len", c.demo_traj_len, "rows per demonstration trajectory")->capture_default_str();
  app.add_option("--demo-share", t.demo_share,
                 "0: demonstrations join the agent's buffer; S in (0, 1): a buffer of their own, S of every minibatch")
      ->capture_default_str();
  bool keep_checkpoint = false;
  app.add_flag("--keep-checkpoint", keep_checkpoint, "keep the checkpoint (with the replay buffer) after the run");
  return cli::RunTool(app, argc, argv, out, err, [&]() {
    t.sac.hidden = ParseWidths(hidden);
    t.sac.critic_lr = t.sac.actor_lr;
    c.drop_finished_checkpoint = !keep_checkpoint;
    std::unique_ptr<const RewardModel> model;
    std::unique_ptr<ModelRewardSource> rewards;
    if (!model_file.empty()) {
      model = std::make_unique<const RewardModel>(LoadModel(model_file));
      rewards = std::make_unique<ModelRewardSource>(model_file, *model);
    }
    EVB_THROW_UNLESS(demo_obs.empty() == demo_act.empty(), "--demo-obs and --demo-act go together");
    EVB_THROW_UNLESS(t.demo_share == 0 || !demo_obs.empty(), "--demo-share needs --demo-obs and --demo-act");
    if (!demo_obs.empty()) {
      c.demo_obs = ReadNpy(demo_obs);
      c.demo_act = ReadNpy(demo_act);
    }
    const LearnerRunResult r = RunOffPolicy(c, rewards.get(), out);
    cli::Json summary;
    summary["env"] = c.env;
    summary["learner"] = "sac";
    summary["reward"] = rewards ? rewards->name() : std::string("true");
    summary["seed"] = c.seed;
    summary["env_steps"] = r.steps;
    summary["iterations"] = r.iterations;
    summary["final_return"] = r.final_return;
    summary["final_return_episodes"] = r.final_return_episodes;
    summary["eval_return"] = r.eval_mean;
    summary["eval_return_std"] = r.eval_std;
    summary["eval_returns"] = r.eval_returns;
    summary["train_seconds"] = r.logged_seconds;
    summary["resumed"] = r.resumed ? 1 : 0;
    summary["demo_replay"] = demo_obs.empty() ? 0 : 1;
    summary["demo_share"] = t.demo_share;
    summary["reward_cap"] = t.reward_cap;
    summary["smooth_reward_weight"] = t.smooth_reward_weight;
    summary["smooth_reward_power"] = t.smooth_reward_power;
    WriteFileAtomically(c.dir + "/final.json", cli::JsonLine(summary) + "\n");
    return 0;
  });
}

}  // namespace evb::learner
