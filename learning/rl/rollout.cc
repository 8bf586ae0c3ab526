#include "learning/rl/rollout.h"

#include <cmath>
#include <utility>

#include "core/base/check.h"

namespace evb::rl {

CallbackRewardSource::CallbackRewardSource(std::string name, Callback callback)
    : name_(std::move(name)), callback_(std::move(callback)) {
  EVB_THROW_UNLESS(callback_ != nullptr, "reward source '" << name_ << "' has no callback");
}

void CallbackRewardSource::Rewards(RowsRef obs, RowsRef act, Vector* rewards) {
  callback_(obs, act, rewards);
  EVB_THROW_UNLESS(rewards->size() == obs.rows(), "reward source '" << name_ << "' returned "
                                                                    << rewards->size() << " rewards for "
                                                                    << obs.rows() << " rows");
  EVB_THROW_UNLESS(rewards->allFinite(), "reward source '" << name_ << "' returned a non-finite reward");
}

RolloutCollector::RolloutCollector(sim::Environment& env)
    : env_(env), low_(env.action_low()), high_(env.action_high()) {
  EVB_THROW_UNLESS(low_.size() == env.act_dim() && high_.size() == env.act_dim(),
                   env.name() << " reports action bounds of " << low_.size() << " and " << high_.size()
                              << " entries for " << env.act_dim() << " action dimensions");
}

RolloutBatch RolloutCollector::Collect(const Agent& agent, int steps, Rng& rng, bool deterministic) {
  EVB_THROW_UNLESS(steps >= 1, "a rollout batch needs at least one step, got " << steps);
  EVB_THROW_UNLESS(agent.obs_dim() == env_.obs_dim() && agent.act_dim() == env_.act_dim(),
                   "the agent acts on " << agent.obs_dim() << " observations and " << agent.act_dim()
                                        << " actions, but " << env_.name() << " has " << env_.obs_dim()
                                        << " and " << env_.act_dim());
  RolloutBatch b;
  b.obs.resize(steps, env_.obs_dim());
  b.act.resize(steps, env_.act_dim());
  b.env_act.resize(steps, env_.act_dim());
  b.true_reward.resize(steps);
  b.terminated.assign(steps, 0);
  b.truncated.assign(steps, 0);
  b.ends.assign(steps, StepEnd::kNone);
  std::vector<Vector> finals;
  for (int t = 0; t < steps; ++t) {
    // reset with a seed from the run's generator when no episode is in progress
    if (!in_episode_) {
      obs_ = env_.Reset(rng());
      episode_return_ = 0.0;
      episode_length_ = 0;
      in_episode_ = true;
      ++episodes_started_;
    }
    // act, step, record
    const Vector a = deterministic ? agent.MeanAction(obs_) : agent.Act(obs_, rng);
    sim::StepResult r;
    try {
      r = env_.Step(a);
    } catch (...) {
      // an environment that threw needs a reset before its next step
      in_episode_ = false;
      throw;
    }
    b.obs.row(t) = obs_.transpose();
    b.act.row(t) = a.transpose();
    b.env_act.row(t) = a.cwiseMax(low_).cwiseMin(high_).transpose();
    b.true_reward[t] = r.reward;
    b.terminated[t] = r.terminated ? 1 : 0;
    b.truncated[t] = r.truncated ? 1 : 0;
    episode_return_ += r.reward;
    ++episode_length_;
    // segment end: termination (no bootstrap), truncation or the batch's end (bootstrap s_{t+1})
    if (r.terminated) {
      b.ends[t] = StepEnd::kTerminated;
    } else if (r.truncated || t + 1 == steps) {
      b.ends[t] = StepEnd::kTruncated;
      b.final_steps.push_back(t);
      finals.push_back(r.observation);
    }
    if (r.terminated || r.truncated) {
      b.episode_returns.push_back(episode_return_);
      b.episode_lengths.push_back(episode_length_);
      in_episode_ = false;
    }
    obs_ = std::move(r.observation);
  }
  b.final_obs.resize(static_cast<Eigen::Index>(finals.size()), env_.obs_dim());
  for (size_t k = 0; k < finals.size(); ++k)
    b.final_obs.row(static_cast<Eigen::Index>(k)) = finals[k].transpose();
  b.reward = b.true_reward;
  return b;
}

RolloutBatch ConcatenateBatches(const std::vector<RolloutBatch>& parts) {
  EVB_THROW_UNLESS(!parts.empty(), "no rollout batches to join");
  Eigen::Index n = 0, finals = 0;
  for (const RolloutBatch& p : parts) {
    EVB_THROW_UNLESS(p.obs.cols() == parts[0].obs.cols() && p.act.cols() == parts[0].act.cols(),
                     "rollout batches of different widths cannot be joined");
    n += p.steps();
    finals += p.final_obs.rows();
  }
  RolloutBatch out;
  out.obs.resize(n, parts[0].obs.cols());
  out.act.resize(n, parts[0].act.cols());
  out.env_act.resize(n, parts[0].act.cols());
  out.true_reward.resize(n);
  out.reward.resize(n);
  out.final_obs.resize(finals, parts[0].obs.cols());
  Eigen::Index at = 0, final_at = 0;
  for (const RolloutBatch& p : parts) {
    // rows at their offset; final steps shifted by it
    const Eigen::Index m = p.steps();
    out.obs.middleRows(at, m) = p.obs;
    out.act.middleRows(at, m) = p.act;
    out.env_act.middleRows(at, m) = p.env_act;
    out.true_reward.segment(at, m) = p.true_reward;
    out.reward.segment(at, m) = p.reward;
    out.final_obs.middleRows(final_at, p.final_obs.rows()) = p.final_obs;
    out.terminated.insert(out.terminated.end(), p.terminated.begin(), p.terminated.end());
    out.truncated.insert(out.truncated.end(), p.truncated.begin(), p.truncated.end());
    out.ends.insert(out.ends.end(), p.ends.begin(), p.ends.end());
    for (Eigen::Index t : p.final_steps) out.final_steps.push_back(at + t);
    out.episode_returns.insert(out.episode_returns.end(), p.episode_returns.begin(), p.episode_returns.end());
    out.episode_lengths.insert(out.episode_lengths.end(), p.episode_lengths.begin(), p.episode_lengths.end());
    at += m;
    final_at += p.final_obs.rows();
  }
  return out;
}

std::vector<double> EvaluateReturns(sim::Environment& env, const Agent& agent, int episodes, uint64_t seed) {
  EVB_THROW_UNLESS(episodes >= 1, "evaluation needs at least one episode, got " << episodes);
  std::vector<double> returns;
  for (int e = 0; e < episodes; ++e) {
    // one full deterministic episode
    Vector obs = env.Reset(seed + static_cast<uint64_t>(e));
    double total = 0.0;
    for (int t = 0; t < env.max_episode_steps() + 1; ++t) {
      sim::StepResult r = env.Step(agent.MeanAction(obs));
      total += r.reward;
      if (r.terminated || r.truncated) break;
      obs = std::move(r.observation);
    }
    returns.push_back(total);
  }
  return returns;
}

void MeanStd(const std::vector<double>& values, double* mean, double* std) {
  *mean = 0.0;
  *std = 0.0;
  if (values.empty()) return;
  for (double v : values) *mean += v;
  *mean /= static_cast<double>(values.size());
  for (double v : values) *std += (v - *mean) * (v - *mean);
  *std = std::sqrt(*std / static_cast<double>(values.size()));
}

}  // namespace evb::rl
