#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/fit.h"

namespace evb {

/// How well a support model tells held-out expert rows from off-support rows.
struct SeparationConfig {
  std::string estimator = "evb";
  EstimatorOptions options;
  uint64_t seed = 0;
  int traj_len = 1000;
  /// Trajectories to hold out in turn (each fold fits on all the others); empty: every one.
  std::vector<int> held_out;
  /// Rows in the batch whose scoring time gives score_rows_per_second.
  int throughput_rows = 4096;
};

/// float32 scores against float64 ones of the same fitted models (SeparationResult).
struct PrecisionCheck {
  double auc_shuffled = 0.0;  ///< the float64 models' AUCs (mean over folds)
  double auc_random = 0.0;
  /// Relative errors |float32 - float64| / float64 over every scored row (held-out expert,
  /// shuffled and random actions) of every fold: Omega's, and the reward's with each fold's
  /// tau (the estimator's fixed tau, else calibrated as reward_fit does on the held-out rows)
  double max_omega_rel_error = 0.0;
  double max_reward_rel_error = 0.0;
  double p99_reward_rel_error = 0.0;
  /// Rows whose float64 reward is at least kRewardFloor (the reward errors' rows), and all rows.
  int64_t rows_compared = 0;
  int64_t rows_scored = 0;
  static constexpr double kRewardFloor = 1e-6;
};

struct SeparationResult {
  /// AUC of the reward: held-out expert rows against the same states with the held-out
  /// trajectory's actions shuffled (mean over folds), and against uniform random actions in
  /// the expert's per-dimension action range.
  double auc_shuffled = 0.0;
  double auc_random = 0.0;
  std::vector<double> fold_auc_shuffled;
  std::vector<double> fold_auc_random;
  /// Mean fit time of one fold and its training rows.
  double fit_seconds = 0.0;
  int64_t fit_rows = 0;
  /// Scoring throughput on a batch of throughput_rows rows (the fold model, all threads).
  double score_rows_per_second = 0.0;

  /// The models' scoring precision. For float32 models, every fold's model is also scored in
  /// float64 (the same fit: only the kernels differ) on the same rows:
  Precision precision = Precision::kFloat64;
  PrecisionCheck float64_check;
};

/// Cross-validated separation by trajectory; progress lines per fold. Throws InputError for bad
/// data or options.
SeparationResult MeasureSeparation(RowsRef obs, RowsRef act, const SeparationConfig& config,
                                   const ProgressFn& progress = {});

}  // namespace evb
