#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "core/estimator.h"
#include "core/model.h"

namespace evb {

/// How tau is chosen.
enum class TauRule {
  kDefault,    ///< the estimator's default: fixed where it has one (paper-linear: 1), else calibrated
  kFixed,      ///< --tau X
  kCalibrate,  ///< --calibrate: cross-fitted by trajectory (method.md "tau")
};

/// Everything reward_fit needs besides the data.
struct FitConfig {
  std::string estimator = "evb";
  EstimatorOptions options;
  uint64_t seed = 0;
  int traj_len = 1000;  ///< rows per trajectory; the rows must be whole trajectories
  TauRule tau_rule = TauRule::kDefault;
  double tau = 0.0;          ///< used with kFixed
  double calibration_q = 0.9;  ///< the q-quantile of held-out expert Omega ...
  double calibration_r = 0.9;  ///< ... gets reward r*
};

/// Progress lines for long fits ("fold 2/4 fitted in 1.3 s"); may be empty.
using ProgressFn = std::function<void(const std::string&)>;

/// Fits a reward model on expert rows [obs, act]: standardiser and estimator on all rows, tau
/// fixed or calibrated on held-out trajectories (fit on n-1 trajectories, score the held-out
/// one, for each of the n), and the reward quantiles recorded in the model's info.
/// Throws InputError for bad data or options (non-finite value, row counts, traj_len).
RewardModel FitRewardModel(RowsRef obs, RowsRef act, const FitConfig& config,
                           const ProgressFn& progress = {});

/// Fits standardiser + estimator (no tau) on rows: the building block of the cross-fit.
/// Returns the model with tau = 1 and power from the estimator.
RewardModel FitSupportOnly(RowsRef rows, int obs_dim, const std::string& estimator,
                           const EstimatorOptions& options, uint64_t seed);

/// Rows of every trajectory but the held-out one (traj_len rows each), and the held-out rows.
RowMatrix RowsExceptTrajectory(RowsRef rows, int traj_len, int held_out);

}  // namespace evb
