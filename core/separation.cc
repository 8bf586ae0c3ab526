#include "core/separation.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>
#include <sstream>

#include "core/base/check.h"
#include "core/base/random.h"
#include "core/metrics.h"
#include "core/reward_transform.h"

namespace evb {

SeparationResult MeasureSeparation(RowsRef obs, RowsRef act, const SeparationConfig& config,
                                   const ProgressFn& progress) {
  EVB_THROW_UNLESS(obs.rows() == act.rows(), "obs has " << obs.rows() << " rows but act has " << act.rows());
  EVB_THROW_UNLESS(config.traj_len > 0 && obs.rows() % config.traj_len == 0,
                   obs.rows() << " rows are not whole trajectories of " << config.traj_len);
  const int n_traj = static_cast<int>(obs.rows() / config.traj_len);
  EVB_THROW_UNLESS(n_traj >= 2, "separation needs at least 2 trajectories, got " << n_traj);
  std::vector<int> folds = config.held_out;
  if (folds.empty()) {
    folds.resize(n_traj);
    std::iota(folds.begin(), folds.end(), 0);
  }
  const RowMatrix rows = ConcatRows(obs, act);
  const int obs_dim = static_cast<int>(obs.cols());
  const Eigen::Index t = config.traj_len;
  const Eigen::RowVectorXd act_min = act.colwise().minCoeff();
  const Eigen::RowVectorXd act_max = act.colwise().maxCoeff();

  SeparationResult result;
  std::vector<double> reward_errors;
  std::vector<double> auc64_shuffled, auc64_random;
  for (int k : folds) {
    EVB_THROW_UNLESS(k >= 0 && k < n_traj, "held-out trajectory " << k << " is not in [0, " << n_traj << ")");
    const RewardModel model =
        FitSupportOnly(RowsExceptTrajectory(rows, config.traj_len, k), obs_dim, config.estimator, config.options,
                       config.seed + 1 + k);
    result.fit_seconds += model.info().fit_seconds / static_cast<double>(folds.size());
    result.fit_rows = model.info().fit_rows;

    // positives: the held-out trajectory; negatives: its states with shuffled / random actions
    const RowMatrix expert = rows.middleRows(static_cast<Eigen::Index>(k) * t, t);
    std::mt19937_64 rng(config.seed * 1000003ull + static_cast<uint64_t>(k));
    const std::vector<Eigen::Index> perm = RandomPermutation(t, rng);
    RowMatrix shuffled = expert, random = expert;
    for (Eigen::Index i = 0; i < t; ++i) {
      shuffled.row(i).tail(act.cols()) = expert.row(perm[i]).tail(act.cols());
      for (Eigen::Index j = 0; j < act.cols(); ++j)
        random(i, obs_dim + j) = act_min[j] + Uniform01(rng) * (act_max[j] - act_min[j]);
    }
    Vector omega_pos, omega_shuf, omega_rand, reward;
    model.Score(expert, &omega_pos, &reward);
    model.Score(shuffled, &omega_shuf, &reward);
    model.Score(random, &omega_rand, &reward);
    // the reward is decreasing in Omega for any tau, so -Omega ranks as the reward does (without
    // the ties that exp() underflow would make far off the support)
    const double auc_s = Auc(-omega_pos, -omega_shuf);
    const double auc_r = Auc(-omega_pos, -omega_rand);
    result.fold_auc_shuffled.push_back(auc_s);
    result.fold_auc_random.push_back(auc_r);
    result.precision = model.precision();
    if (model.precision() == Precision::kFloat32) {
      // the same fitted model in float64, and the reward transform reward_fit would give it
      RewardModel twin = RewardModel::Deserialize(model.Serialize());
      twin.set_precision(Precision::kFloat64);
      RewardTransform transform = model.transform();
      const double fixed_tau = model.estimator().default_tau();
      transform.tau = fixed_tau > 0 ? fixed_tau : CalibrateTau(omega_pos, 0.9, 0.9, transform.power);
      Vector pos64, shuf64, rand64;
      twin.Score(expert, &pos64, &reward);
      twin.Score(shuffled, &shuf64, &reward);
      twin.Score(random, &rand64, &reward);
      auc64_shuffled.push_back(Auc(-pos64, -shuf64));
      auc64_random.push_back(Auc(-pos64, -rand64));
      PrecisionCheck& c = result.float64_check;
      const auto compare = [&](const Vector& o32, const Vector& o64) {
        const Vector r32 = transform.Apply(o32), r64 = transform.Apply(o64);
        for (Eigen::Index i = 0; i < o64.size(); ++i) {
          ++c.rows_scored;
          if (o64[i] > 0) c.max_omega_rel_error = std::max(c.max_omega_rel_error, std::abs(o32[i] - o64[i]) / o64[i]);
          if (r64[i] >= PrecisionCheck::kRewardFloor) {
            ++c.rows_compared;
            reward_errors.push_back(std::abs(r32[i] - r64[i]) / r64[i]);
          }
        }
      };
      compare(omega_pos, pos64);
      compare(omega_shuf, shuf64);
      compare(omega_rand, rand64);
    }
    if (progress) {
      std::ostringstream line;
      line << "fold " << k << ": fit " << model.info().fit_seconds << " s, AUC shuffled " << auc_s << ", random "
           << auc_r;
      progress(line.str());
    }

    // throughput: a batch of throughput_rows rows tiled from the held-out rows
    if (k == folds.front() && config.throughput_rows > 0) {
      RowMatrix batch(config.throughput_rows, rows.cols());
      for (Eigen::Index i = 0; i < batch.rows(); ++i) batch.row(i) = shuffled.row(i % t);
      Vector omega;
      model.Score(batch, &omega, &reward);  // warm-up
      double best = 1e30;
      for (int rep = 0; rep < 3; ++rep) {
        const auto start = std::chrono::steady_clock::now();
        model.Score(batch, &omega, &reward);
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      }
      result.score_rows_per_second = static_cast<double>(batch.rows()) / best;
    }
  }
  const auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
  result.auc_shuffled = mean(result.fold_auc_shuffled);
  result.auc_random = mean(result.fold_auc_random);
  if (!reward_errors.empty()) {
    PrecisionCheck& c = result.float64_check;
    c.auc_shuffled = mean(auc64_shuffled);
    c.auc_random = mean(auc64_random);
    std::sort(reward_errors.begin(), reward_errors.end());
    c.max_reward_rel_error = reward_errors.back();
    c.p99_reward_rel_error = reward_errors[static_cast<size_t>(0.99 * static_cast<double>(reward_errors.size() - 1))];
  }
  return result;
}

}  // namespace evb
