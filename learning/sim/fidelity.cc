#include "learning/sim/fidelity.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "core/base/check.h"
#include "learning/sim/locomotion.h"
#include "core/base/random.h"

namespace evb::sim {

double Quantile(std::vector<double>& values, double q) {
  EVB_DEMAND(!values.empty() && q >= 0.0 && q <= 1.0);
  const double pos = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  std::nth_element(values.begin(), values.begin() + static_cast<long>(lo), values.end());
  const double v_lo = values[lo];
  if (lo + 1 >= values.size()) return v_lo;
  const double v_hi = *std::min_element(values.begin() + static_cast<long>(lo) + 1, values.end());
  return v_lo + (pos - static_cast<double>(lo)) * (v_hi - v_lo);
}

FidelityReport MeasureFidelity(const std::string& env_name, const RowMatrix& obs, const RowMatrix& act,
                               int traj_len, ModelPtr model) {
  auto env = MakeMujocoEnvironment(env_name, std::move(model));
  const int n = static_cast<int>(obs.rows());
  const int d = env->obs_dim();
  EVB_THROW_UNLESS(obs.cols() == d,
                   env_name << ": observations have " << obs.cols() << " columns, expected " << d);
  EVB_THROW_UNLESS(act.cols() == env->act_dim(),
                   env_name << ": actions have " << act.cols() << " columns, expected " << env->act_dim());
  EVB_THROW_UNLESS(act.rows() == n,
                   env_name << ": " << n << " observation rows but " << act.rows() << " action rows");
  EVB_THROW_UNLESS(traj_len >= 2 && n > 0 && n % traj_len == 0,
                   env_name << ": " << n << " rows are not whole trajectories of " << traj_len);
  const int nq = env->model().nq, nv = env->model().nv;
  const int vx = nq - 1;  // observation column of the forward velocity qvel[0]
  const double clip = env->ObservationVelocityClip();
  const auto t0 = std::chrono::steady_clock::now();

  FidelityReport r;
  r.env = env_name;
  r.rows = n;
  r.trajectories = n / traj_len;
  r.dims = env->ObservationNames();
  const Eigen::RowVectorXd mean = obs.colwise().mean();
  r.expert_std = ((obs.rowwise() - mean).array().square().colwise().sum() / n).sqrt().transpose();
  for (int j = 0; j < d; ++j) {
    if (r.expert_std[j] < 1e-12) r.expert_std[j] = 1.0;  // a constant column: absolute error
  }
  std::vector<std::vector<double>> errors(d);
  r.returns.assign(r.trajectories, 0.0);
  r.estimated_rows.assign(r.trajectories, 0);
  r.returns_from_velocity.assign(r.trajectories, 0.0);

  for (int t = 0; t < n; ++t) {
    const int k = t / traj_len;
    const bool last = (t % traj_len) == traj_len - 1;
    const Eigen::VectorXd row = obs.row(t).transpose();
    const Eigen::VectorXd a = act.row(t).transpose();
    const bool clipped = !(row.tail(nv).array().abs() < clip).all();
    // the recorded-velocity estimate of the forward term (trapezoid over the step)
    const double v_est = last ? row[vx] : 0.5 * (row[vx] + obs(t + 1, vx));
    const double other_terms = env->healthy_reward() - env->ctrl_cost_weight() * a.squaredNorm();
    r.returns_from_velocity[k] += v_est + other_terms;
    if (clipped) {
      r.returns[k] += v_est + other_terms;
      ++r.estimated_rows[k];
      if (last) {
        ++r.skipped_end;
      } else {
        ++r.skipped_clipped;
      }
      continue;
    }
    env->SetStateFromObservation(row, 0.0);
    const StepResult s = env->Step(a);
    r.returns[k] += s.reward;
    if (last) {
      ++r.skipped_end;
      continue;
    }
    ++r.replayed;
    if (!env->IsHealthy() && env->TerminatesWhenUnhealthy()) ++r.unhealthy;
    for (int j = 0; j < d; ++j)
      errors[j].push_back(std::abs(s.observation[j] - obs(t + 1, j)) / r.expert_std[j]);
  }
  EVB_THROW_UNLESS(r.replayed > 0, env_name << ": no row could be replayed");

  r.median.resize(d);
  r.p90.resize(d);
  r.max.resize(d);
  std::vector<double> pooled;
  pooled.reserve(static_cast<size_t>(d) * r.replayed);
  for (int j = 0; j < d; ++j) {
    pooled.insert(pooled.end(), errors[j].begin(), errors[j].end());
    r.max[j] = *std::max_element(errors[j].begin(), errors[j].end());
    r.median[j] = Quantile(errors[j], 0.5);
    r.p90[j] = Quantile(errors[j], 0.9);
  }
  r.worst_dim = static_cast<int>(std::max_element(r.median.data(), r.median.data() + d) - r.median.data());
  r.pooled_max = *std::max_element(pooled.begin(), pooled.end());
  for (double e : pooled) r.pooled_mean += e / static_cast<double>(pooled.size());
  r.pooled_median = Quantile(pooled, 0.5);
  r.pooled_p90 = Quantile(pooled, 0.9);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

BenchResult BenchEnvironment(const std::string& env_name, long long steps_per_thread, int threads,
                             uint64_t seed) {
  EVB_THROW_UNLESS(steps_per_thread > 0 && threads > 0, "bench needs positive steps and threads");
  SharedModel(env_name);  // compile once before the clock starts (and fail early on a bad name)
  std::vector<long long> episodes(threads, 0);
  std::vector<std::exception_ptr> failures(threads);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i) {
    pool.emplace_back([&, i] {
      try {
        auto env = MakeMujocoEnvironment(env_name);
        std::mt19937_64 rng(seed + static_cast<uint64_t>(i));
        Eigen::VectorXd a(env->act_dim());
        env->Reset(rng());
        for (long long s = 0; s < steps_per_thread; ++s) {
          for (int j = 0; j < a.size(); ++j) a[j] = Uniform(rng, -1.0, 1.0);
          const StepResult r = env->Step(a);
          if (r.terminated || r.truncated) {
            ++episodes[i];
            env->Reset(rng());
          }
        }
      } catch (...) {
        failures[i] = std::current_exception();
      }
    });
  }
  for (auto& t : pool) t.join();
  for (auto& f : failures) {
    if (f) std::rethrow_exception(f);
  }
  BenchResult b;
  b.env = env_name;
  b.threads = threads;
  b.steps = steps_per_thread * threads;
  for (long long e : episodes) b.episodes += e;
  b.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  b.steps_per_second = static_cast<double>(b.steps) / b.seconds;
  return b;
}

}  // namespace evb::sim
