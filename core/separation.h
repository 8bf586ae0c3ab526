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
};

/// Cross-validated separation by trajectory; progress lines per fold. Throws InputError for bad
/// data or options.
SeparationResult MeasureSeparation(RowsRef obs, RowsRef act, const SeparationConfig& config,
                                   const ProgressFn& progress = {});

}  // namespace evb
