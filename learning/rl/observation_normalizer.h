#pragma once

#include <cstdint>

#include "core/base/serialize.h"
#include "core/base/types.h"

namespace evb::rl {

/// Running per-dimension observation normalisation z = clip((x - mean) / std, -clip, clip), the
/// policy and value input of OpenAI baselines' TRPO (its RunningMeanStd: variance floored at
/// 1e-2, clip 5).
///
/// Mean and variance are exact over every row passed to Update (Welford's recurrence, merged per
/// batch by Chan et al.'s pairwise formula, so one batch update equals row-by-row updates up to
/// rounding). Before the first update the map is z = clip(x) (mean 0, variance 1). A frozen
/// normaliser ignores Update (evaluation, or a fixed normalisation after pre-training).
///
/// Threading: Apply is const and safe for concurrent callers; Update / set_frozen / Load are not.
class ObservationNormalizer {
 public:
  /// baselines' clip range and variance floor.
  static constexpr double kDefaultClip = 5.0;
  static constexpr double kDefaultMinVariance = 1e-2;

  /// An empty normaliser (dim() == 0), to be filled by Load.
  ObservationNormalizer() = default;
  /// A normaliser for `dim` columns; throws InputError for dim < 1, clip <= 0 or a negative
  /// variance floor.
  explicit ObservationNormalizer(int dim, double clip = kDefaultClip,
                                 double min_variance = kDefaultMinVariance);

  /// Adds the rows of obs (n x dim()) to the running moments unless frozen; throws InputError on
  /// a column mismatch or a non-finite entry.
  void Update(RowsRef obs);
  /// The normalised, clipped rows (n x dim()).
  RowMatrix Apply(RowsRef obs) const;

  /// Number of columns normalised (0 when empty).
  int dim() const { return static_cast<int>(mean_.size()); }
  /// Rows seen so far.
  int64_t count() const { return count_; }
  /// Running mean (zero before the first update).
  const Vector& mean() const { return mean_; }
  /// Running population variance (one before the first update).
  Vector variance() const;
  /// The divisor sqrt(max(variance, min_variance)) applied by Apply.
  Vector std() const;
  /// The clip range, the variance floor and whether Update is ignored.
  double clip() const { return clip_; }
  double min_variance() const { return min_variance_; }
  bool frozen() const { return frozen_; }
  /// Freezes (true) or resumes (false) the running statistics.
  void set_frozen(bool frozen) { frozen_ = frozen; }

  /// Appends a tagged record (dimension, clip, floor, frozen flag, count, mean, M2).
  void Save(ByteWriter& out) const;
  /// Reads what Save wrote; throws FormatError on a wrong tag, inconsistent sizes or values.
  static ObservationNormalizer Load(ByteReader& in);

  /// Same settings and bit-identical statistics.
  bool operator==(const ObservationNormalizer& other) const;

 private:
  double clip_ = kDefaultClip;
  double min_variance_ = kDefaultMinVariance;
  bool frozen_ = false;
  int64_t count_ = 0;
  Vector mean_;
  Vector m2_;  // sum of squared deviations from the mean
};

}  // namespace evb::rl
