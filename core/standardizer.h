#pragma once

#include "core/base/serialize.h"
#include "core/base/types.h"

namespace evb {

/// Per-dimension affine map z = (x - mean) / scale, fitted on expert rows. A dimension whose
/// std is below kMinScale keeps scale 1 (constant columns are centred, not blown up).
class Standardizer {
 public:
  static constexpr double kMinScale = 1e-8;

  /// Identity map of dimension d (used by estimators that work on raw rows).
  static Standardizer Identity(int d);
  /// Mean and (population) standard deviation per column.
  static Standardizer Fit(RowsRef rows);

  RowMatrix Apply(RowsRef rows) const;
  int dim() const { return static_cast<int>(mean_.size()); }
  bool is_identity() const;
  const Vector& mean() const { return mean_; }
  const Vector& scale() const { return scale_; }

  void Save(ByteWriter& out) const;
  static Standardizer Load(ByteReader& in);

 private:
  Vector mean_;
  Vector scale_;
  Vector inv_scale_;
};

}  // namespace evb
