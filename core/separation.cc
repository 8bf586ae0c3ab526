#include "core/separation.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>
#include <sstream>

#include "core/base/check.h"
#include "core/base/random.h"
#include "core/metrics.h"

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
  return result;
}

}  // namespace evb
