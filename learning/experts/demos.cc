#include "learning/experts/demos.h"

#include <cmath>
#include <memory>

#include "core/base/check.h"
#include "core/io/npy.h"
#include "learning/rl/rollout.h"
#include "learning/sim/locomotion.h"
#include "tools/cli/json.h"

namespace evb::experts {

Episode RunEpisode(sim::Environment& env, const rl::Agent& agent, uint64_t seed, bool deterministic,
                   Rng& rng) {
  EVB_THROW_UNLESS(agent.obs_dim() == env.obs_dim() && agent.act_dim() == env.act_dim(),
                   "the policy acts on " << agent.obs_dim() << " observations and " << agent.act_dim()
                                         << " actions, but " << env.name() << " has " << env.obs_dim()
                                         << " and " << env.act_dim()
                                         << " (an actor trained on another environment?)");
  Episode e;
  e.seed = seed;
  std::vector<Vector> obs, act;
  Vector o = env.Reset(seed);
  for (int t = 0; t < env.max_episode_steps(); ++t) {
    // act, step, record the raw action
    Vector a = deterministic ? agent.MeanAction(o) : agent.Act(o, rng);
    sim::StepResult r = env.Step(a);
    obs.push_back(std::move(o));
    act.push_back(std::move(a));
    e.true_return += r.reward;
    if (r.terminated || r.truncated) {
      e.terminated = r.terminated;
      break;
    }
    o = std::move(r.observation);
  }
  // rows in time order
  e.length = static_cast<int>(obs.size());
  e.obs.resize(e.length, env.obs_dim());
  e.act.resize(e.length, env.act_dim());
  for (int t = 0; t < e.length; ++t) {
    e.obs.row(t) = obs[t].transpose();
    e.act.row(t) = act[t].transpose();
  }
  return e;
}

DemoSet CollectDemos(const DemoOptions& options, const rl::Agent& agent) {
  EVB_THROW_UNLESS(options.episodes >= 1, "--episodes must be at least 1, got " << options.episodes);
  EVB_THROW_UNLESS(options.max_attempts >= 0, "--max-attempts must be >= 0, got " << options.max_attempts);
  const std::unique_ptr<sim::Environment> env = sim::MakeEnvironment(options.env);
  const int max_attempts = options.max_attempts > 0 ? options.max_attempts : 10 * options.episodes;
  Rng rng(options.seed);
  DemoSet set;
  // episodes until enough are kept; short ones are left out unless asked for
  while (static_cast<int>(set.kept.size()) < options.episodes) {
    EVB_THROW_UNLESS(
        set.attempts < max_attempts,
        "only " << set.kept.size() << " of " << set.attempts << " episodes of " << options.env
                << " ran the full " << env->max_episode_steps()
                << " steps; pass --keep-short to keep shorter ones or --max-attempts to try more");
    Episode e = RunEpisode(*env, agent, options.seed + static_cast<uint64_t>(set.attempts),
                           options.deterministic, rng);
    ++set.attempts;
    if (e.length == env->max_episode_steps() && !e.terminated) {
      set.kept.push_back(std::move(e));
    } else if (options.keep_short) {
      set.kept.push_back(std::move(e));
    } else {
      set.discarded.push_back(e.true_return);
    }
  }
  return set;
}

std::string WriteDemos(const std::string& prefix, const DemoOptions& options, const std::string& actor_path,
                       const DemoSet& demos) {
  EVB_DEMAND(!demos.kept.empty());
  // the episodes' rows one after another
  Eigen::Index rows = 0;
  for (const Episode& e : demos.kept) rows += e.length;
  RowMatrix obs(rows, demos.kept[0].obs.cols()), act(rows, demos.kept[0].act.cols());
  Eigen::Index at = 0;
  std::vector<double> returns, lengths, seeds, terminated;
  for (const Episode& e : demos.kept) {
    obs.middleRows(at, e.length) = e.obs;
    act.middleRows(at, e.length) = e.act;
    at += e.length;
    returns.push_back(e.true_return);
    lengths.push_back(e.length);
    seeds.push_back(static_cast<double>(e.seed));
    terminated.push_back(e.terminated ? 1.0 : 0.0);
  }
  WriteNpy(prefix + ".observations.npy", obs);
  WriteNpy(prefix + ".actions.npy", act);
  // the sidecar: per-trajectory returns, lengths, reset seeds
  double mean = 0, std = 0;
  rl::MeanStd(returns, &mean, &std);
  cli::Json json;
  json["env"] = options.env;
  json["actor"] = actor_path;
  json["trajectories"] = demos.kept.size();
  json["rows"] = static_cast<long long>(rows);
  json["deterministic"] = options.deterministic;
  json["seed"] = options.seed;
  json["returns"] = returns;
  json["mean_return"] = mean;
  json["std_return"] = std;
  json["lengths"] = lengths;
  json["reset_seeds"] = seeds;
  json["terminated"] = terminated;
  json["attempts"] = demos.attempts;
  json["discarded_returns"] = demos.discarded;
  const std::string text = cli::JsonLine(json) + "\n";
  WriteFileAtomically(prefix + ".json", text);
  return text;
}

}  // namespace evb::experts
