#include "learning/workers/wire.h"

#include <cmath>

namespace evb::workers {

namespace {

bool Finite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

void BatchToWire(const rl::RolloutBatch& b, evblcm::rollout_batch* m) {
  const auto n = static_cast<int32_t>(b.steps());
  const auto flat = [](const auto& x) { return std::vector<double>(x.data(), x.data() + x.size()); };
  m->steps = n;
  m->obs_dim = static_cast<int32_t>(b.obs.cols());
  m->act_dim = static_cast<int32_t>(b.act.cols());
  m->obs = flat(b.obs);
  m->act = flat(b.act);
  m->env_act = flat(b.env_act);
  m->true_reward = flat(b.true_reward);
  m->reward = flat(b.reward);
  m->flags.resize(static_cast<size_t>(n));
  for (int32_t t = 0; t < n; ++t)
    m->flags[t] = static_cast<int8_t>((b.terminated[t] ? 1 : 0) | (b.truncated[t] ? 2 : 0) |
                                      (static_cast<int>(b.ends[t]) << 2));
  m->final_steps.assign(b.final_steps.begin(), b.final_steps.end());
  m->final_obs = flat(b.final_obs);
  m->episode_returns = b.episode_returns;
  m->episode_lengths.assign(b.episode_lengths.begin(), b.episode_lengths.end());
  m->obs_len = static_cast<int32_t>(m->obs.size());
  m->act_len = static_cast<int32_t>(m->act.size());
  m->env_act_len = static_cast<int32_t>(m->env_act.size());
  m->true_reward_len = static_cast<int32_t>(m->true_reward.size());
  m->reward_len = static_cast<int32_t>(m->reward.size());
  m->flags_len = static_cast<int32_t>(m->flags.size());
  m->num_final = static_cast<int32_t>(m->final_steps.size());
  m->final_obs_len = static_cast<int32_t>(m->final_obs.size());
  m->num_episodes = static_cast<int32_t>(m->episode_returns.size());
}

std::optional<rl::RolloutBatch> BatchFromWire(const evblcm::rollout_batch& m, int expected_steps, int obs_dim,
                                              int act_dim, std::string* error) {
  const auto fail = [&](const std::string& why) {
    *error = why;
    return std::nullopt;
  };
  const auto sized = [](int32_t field, size_t array, int64_t want) {
    return int64_t{field} == want && static_cast<int64_t>(array) == want;
  };
  // shape, then every size field against its array and the shape
  if (m.steps != expected_steps || m.obs_dim != obs_dim || m.act_dim != act_dim)
    return fail("the batch has " + std::to_string(m.steps) + " steps of obs_dim " +
                std::to_string(m.obs_dim) + " and act_dim " + std::to_string(m.act_dim) + "; expected " +
                std::to_string(expected_steps) + " steps of " + std::to_string(obs_dim) + " and " +
                std::to_string(act_dim));
  const int64_t n = m.steps;
  if (!sized(m.obs_len, m.obs.size(), n * obs_dim) || !sized(m.act_len, m.act.size(), n * act_dim) ||
      !sized(m.env_act_len, m.env_act.size(), n * act_dim) ||
      !sized(m.true_reward_len, m.true_reward.size(), n) || !sized(m.reward_len, m.reward.size(), n) ||
      !sized(m.flags_len, m.flags.size(), n) || !sized(m.num_final, m.final_steps.size(), m.num_final) ||
      !sized(m.final_obs_len, m.final_obs.size(), int64_t{m.num_final} * obs_dim) ||
      !sized(m.num_episodes, m.episode_returns.size(), m.num_episodes) ||
      m.episode_lengths.size() != static_cast<size_t>(m.num_episodes))
    return fail("a size field disagrees with its array or with the batch's shape");
  if (!Finite(m.obs) || !Finite(m.act) || !Finite(m.env_act) || !Finite(m.true_reward) || !Finite(m.reward) ||
      !Finite(m.final_obs) || !Finite(m.episode_returns))
    return fail("the batch holds a non-finite value");

  // step ends: flags consistent, final_steps exactly the truncated ends, the last step an end
  rl::RolloutBatch b;
  b.terminated.resize(static_cast<size_t>(n));
  b.truncated.resize(static_cast<size_t>(n));
  b.ends.resize(static_cast<size_t>(n));
  size_t next_final = 0;
  for (int64_t t = 0; t < n; ++t) {
    const int f = static_cast<uint8_t>(m.flags[t]);
    const int end = f >> 2;
    const bool terminated = f & 1, truncated = f & 2;
    const bool valid = end <= static_cast<int>(rl::StepEnd::kTruncated) &&
                       (terminated                  ? end == static_cast<int>(rl::StepEnd::kTerminated)
                        : (truncated || t + 1 == n) ? end == static_cast<int>(rl::StepEnd::kTruncated)
                                                    : end == static_cast<int>(rl::StepEnd::kNone));
    if (!valid) return fail("step " + std::to_string(t) + " has inconsistent end flags " + std::to_string(f));
    b.terminated[t] = terminated;
    b.truncated[t] = truncated;
    b.ends[t] = static_cast<rl::StepEnd>(end);
    if (b.ends[t] == rl::StepEnd::kTruncated) {
      if (next_final >= m.final_steps.size() || m.final_steps[next_final] != t)
        return fail("final_steps do not list the truncated step " + std::to_string(t));
      b.final_steps.push_back(t);
      ++next_final;
    }
  }
  if (next_final != m.final_steps.size()) return fail("final_steps list steps that are not truncated");
  for (int32_t len : m.episode_lengths)
    if (len < 1) return fail("an episode length of " + std::to_string(len) + " steps");

  // the arrays, row-major
  using Map = Eigen::Map<const RowMatrix>;
  b.obs = Map(m.obs.data(), n, obs_dim);
  b.act = Map(m.act.data(), n, act_dim);
  b.env_act = Map(m.env_act.data(), n, act_dim);
  b.true_reward = Eigen::Map<const Vector>(m.true_reward.data(), n);
  b.reward = Eigen::Map<const Vector>(m.reward.data(), n);
  b.final_obs = Map(m.final_obs.data(), m.num_final, obs_dim);
  b.episode_returns = m.episode_returns;
  b.episode_lengths.assign(m.episode_lengths.begin(), m.episode_lengths.end());
  return b;
}

}  // namespace evb::workers
