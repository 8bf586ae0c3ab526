#include "core/fit.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include "core/base/check.h"
#include "core/metrics.h"
#include "core/registry.h"

namespace evb {

namespace {
double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

std::vector<double> RewardQuantiles(const Vector& reward) {
  return {Quantile(reward, 0.1), Quantile(reward, 0.5), Quantile(reward, 0.9)};
}

std::string FormatSeconds(double s) {
  std::ostringstream out;
  out.precision(3);
  out << s << " s";
  return out.str();
}
}  // namespace

RowMatrix RowsExceptTrajectory(RowsRef rows, int traj_len, int held_out) {
  const Eigen::Index n = rows.rows();
  EVB_DEMAND(traj_len > 0 && n % traj_len == 0);
  RowMatrix out(n - traj_len, rows.cols());
  const Eigen::Index start = static_cast<Eigen::Index>(held_out) * traj_len;
  out.topRows(start) = rows.topRows(start);
  out.bottomRows(n - start - traj_len) = rows.bottomRows(n - start - traj_len);
  return out;
}

RewardModel FitSupportOnly(RowsRef rows, int obs_dim, const std::string& estimator,
                           const EstimatorOptions& options, uint64_t seed) {
  auto est = MakeEstimator(estimator, options);
  const int d = static_cast<int>(rows.cols());
  Standardizer standardizer = est->standardize_input() ? Standardizer::Fit(rows) : Standardizer::Identity(d);
  const auto start = std::chrono::steady_clock::now();
  est->Fit(standardizer.is_identity() ? RowMatrix(rows) : standardizer.Apply(rows), seed);
  ModelInfo info;
  info.obs_dim = obs_dim;
  info.act_dim = d - obs_dim;
  info.seed = seed;
  info.fit_rows = rows.rows();
  info.fit_seconds = Seconds(start);
  RewardTransform transform{1.0, est->reward_power()};
  return RewardModel(std::move(standardizer), std::move(est), transform, std::move(info));
}

RewardModel FitRewardModel(RowsRef obs, RowsRef act, const FitConfig& config, const ProgressFn& progress) {
  const auto say = [&](const std::string& line) {
    if (progress) progress(line);
  };
  EVB_THROW_UNLESS(obs.rows() == act.rows(), "obs has " << obs.rows() << " rows but act has " << act.rows()
                                                         << "; they must pair up row by row");
  EVB_THROW_UNLESS(obs.rows() > 0 && obs.cols() > 0 && act.cols() > 0,
                   "empty expert data: obs " << obs.rows() << " x " << obs.cols() << ", act " << act.rows() << " x "
                                             << act.cols());
  RequireFinite(obs, "obs");
  RequireFinite(act, "act");
  EVB_THROW_UNLESS(config.traj_len > 0, "--traj-len must be positive, got " << config.traj_len);
  EVB_THROW_UNLESS(obs.rows() % config.traj_len == 0,
                   obs.rows() << " rows are not whole trajectories of --traj-len " << config.traj_len);
  const RowMatrix rows = ConcatRows(obs, act);
  const int obs_dim = static_cast<int>(obs.cols());
  const int n_traj = static_cast<int>(rows.rows() / config.traj_len);

  // the estimator's own default decides between a fixed tau and calibration
  const auto probe = MakeEstimator(config.estimator, config.options);
  TauRule rule = config.tau_rule;
  double tau = config.tau;
  if (rule == TauRule::kDefault) {
    if (probe->default_tau() > 0) {
      rule = TauRule::kFixed;
      tau = probe->default_tau();
    } else {
      rule = TauRule::kCalibrate;
    }
  }
  if (rule == TauRule::kFixed) {
    EVB_THROW_UNLESS(tau > 0 && std::isfinite(tau), "--tau must be a positive number, got " << tau);
  }

  // cross-fit: held-out Omega of every trajectory from a model fitted on the others
  Vector held_out_omega;
  if (rule == TauRule::kCalibrate) {
    EVB_THROW_UNLESS(n_traj >= 2, "--calibrate needs at least 2 trajectories to hold one out, got "
                                      << n_traj << " of --traj-len " << config.traj_len);
    held_out_omega.resize(rows.rows());
    for (int k = 0; k < n_traj; ++k) {
      const auto start = std::chrono::steady_clock::now();
      const RewardModel fold = FitSupportOnly(RowsExceptTrajectory(rows, config.traj_len, k), obs_dim,
                                              config.estimator, config.options, config.seed + 1 + k);
      Vector omega, reward;
      fold.Score(rows.middleRows(static_cast<Eigen::Index>(k) * config.traj_len, config.traj_len), &omega, &reward);
      held_out_omega.segment(static_cast<Eigen::Index>(k) * config.traj_len, config.traj_len) = omega;
      say("calibration fold " + std::to_string(k + 1) + "/" + std::to_string(n_traj) + " fitted and scored in " +
          FormatSeconds(Seconds(start)));
    }
  }

  // the model itself, on every row
  const auto start = std::chrono::steady_clock::now();
  RewardModel full = FitSupportOnly(rows, obs_dim, config.estimator, config.options, config.seed);
  const double fit_seconds = Seconds(start);
  say("model fitted on " + std::to_string(rows.rows()) + " rows in " + FormatSeconds(fit_seconds));

  ModelInfo info = full.info();
  info.traj_len = config.traj_len;
  info.fit_seconds = fit_seconds;
  RewardTransform transform = full.transform();
  if (rule == TauRule::kCalibrate) {
    transform.tau = CalibrateTau(held_out_omega, config.calibration_q, config.calibration_r, transform.power);
    info.tau_rule = "calibrated";
    info.calibration_q = config.calibration_q;
    info.calibration_r = config.calibration_r;
    info.held_out_reward_quantiles = RewardQuantiles(transform.Apply(held_out_omega));
  } else {
    transform.tau = tau;
    info.tau_rule = "fixed";
  }
  Vector omega, reward;
  full.Score(rows, &omega, &reward);
  info.in_sample_reward_quantiles = RewardQuantiles(transform.Apply(omega));

  full.set_transform(transform);
  full.set_info(std::move(info));
  return full;
}

}  // namespace evb
