#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/reward_transform.h"
#include "core/standardizer.h"

namespace evb {

/// What a model file records about how the model was made.
struct ModelInfo {
  int obs_dim = 0;
  int act_dim = 0;
  uint64_t seed = 0;
  int64_t fit_rows = 0;
  int32_t traj_len = 0;
  double fit_seconds = 0.0;
  std::string tau_rule;  ///< "fixed" or "calibrated"
  double calibration_q = 0.0;
  double calibration_r = 0.0;
  /// held-out (cross-fitted) expert reward quantiles 0.1, 0.5, 0.9 (empty if not measured)
  std::vector<double> held_out_reward_quantiles;
  /// in-sample expert reward quantiles 0.1, 0.5, 0.9
  std::vector<double> in_sample_reward_quantiles;
};

/// A fitted support model as the tools and the server hold it: the standardiser, the estimator
/// and the reward transform, with the facts of its fit.
///
/// Threading: Score is const and safe for concurrent callers.
class RewardModel {
 public:
  /// Version of the model file format this build writes; it reads kOldestFormatVersion on.
  /// 2 added the scoring precision (a version-1 file is float64).
  static constexpr uint32_t kFormatVersion = 2;
  static constexpr uint32_t kOldestFormatVersion = 1;

  RewardModel(Standardizer standardizer, std::unique_ptr<SupportEstimator> estimator,
              RewardTransform transform, ModelInfo info);

  /// Omega and reward for rows = [obs, act] (n x (obs_dim + act_dim)); omega and reward are
  /// resized. Throws InputError on a dimension mismatch.
  void Score(RowsRef rows, Vector* omega, Vector* reward) const;

  int dim() const { return info_.obs_dim + info_.act_dim; }
  const ModelInfo& info() const { return info_; }
  const SupportEstimator& estimator() const { return *estimator_; }
  const Standardizer& standardizer() const { return standardizer_; }
  const RewardTransform& transform() const { return transform_; }

  /// Replace the reward transform / the recorded facts (not thread-safe: before serving).
  void set_transform(const RewardTransform& transform) { transform_ = transform; }
  void set_info(ModelInfo info);
  /// Switch the estimator's scoring arithmetic (not thread-safe: before serving); throws
  /// InputError for float32 on an estimator without float32 kernels.
  void set_precision(Precision precision) { estimator_->set_precision(precision); }
  Precision precision() const { return estimator_->precision(); }

  /// Model file bytes: magic, format version, length, payload, FNV-1a checksum.
  std::vector<uint8_t> Serialize() const;
  /// Parses model file bytes; throws FormatError naming the problem (not a model file, wrong
  /// version, truncated, checksum mismatch, inconsistent payload).
  static RewardModel Deserialize(const std::vector<uint8_t>& bytes);

 private:
  Standardizer standardizer_;
  std::unique_ptr<SupportEstimator> estimator_;
  RewardTransform transform_;
  ModelInfo info_;
};

/// [obs, act] side by side; throws InputError when the row counts differ.
RowMatrix ConcatRows(RowsRef obs, RowsRef act);

/// Throws InputError naming the first non-finite value (row and column) of a named array.
void RequireFinite(RowsRef values, const std::string& name);

}  // namespace evb
