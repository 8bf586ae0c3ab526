#pragma once

#include <cstdint>
#include <string>

#include "core/base/serialize.h"
#include "core/base/types.h"
#include "core/kernels/row_projection.h"
#include "core/precision.h"

namespace evb {

/// The sieve bases of the EVB estimator (method.md, estimator 1).
enum class SieveBasisKind {
  kLinear,       ///< [1, x], p = d + 1
  kPoly2,        ///< [1, x, x_i x_j for i <= j], p = 1 + d + d(d+1)/2
  kRff,          ///< [1, sqrt(2/L) cos(W x + b)], W ~ N(0, 1/l^2), b ~ U[0, 2pi)
  kRelu,         ///< [1, max(0, W x + b) / sqrt(L)], W ~ N(0, 2/d), b ~ N(0, 1)
  kPaperLinear,  ///< raw x, no intercept (the paper code's variant), p = d
};

/// Parses "linear", "poly2", "rff", "relu", "paper-linear"; throws InputError otherwise.
SieveBasisKind ParseSieveBasis(const std::string& name);
std::string SieveBasisName(SieveBasisKind kind);

/// A fitted feature map xi: R^d -> R^p. Random bases draw their weights from the seed at Fit;
/// the rff length scale comes from the median heuristic over the fitting rows unless given.
///
/// Threading: Apply is const and safe for concurrent callers.
class SieveBasis {
 public:
  SieveBasis() = default;

  /// features: L for rff / relu (ignored otherwise); lengthscale: > 0 fixed, 0 median heuristic.
  static SieveBasis Fit(SieveBasisKind kind, RowsRef rows, int features, double lengthscale,
                        uint64_t seed);

  /// xi for every row of x (n x d) into out (n x p), resized if needed.
  void Apply(RowsRef x, RowMatrix* out) const;
  /// The same in float32 (the same operations in the same order, on float32 copies of the
  /// weights), row-stable: a row's features do not depend on the other rows of x (the rff and
  /// relu projections go through kernels::RowProjection, not a GEMM). PrepareFloat32 must have
  /// been called since the last Fit or Load.
  void ApplyFloat32(const Eigen::Ref<const RowMatrixF>& x, RowMatrixF* out) const;
  void PrepareFloat32();

  SieveBasisKind kind() const { return kind_; }
  int input_dim() const { return input_dim_; }
  int output_dim() const { return output_dim_; }
  /// rff length scale actually used (0 for other bases).
  double lengthscale() const { return lengthscale_; }

  void Save(ByteWriter& out) const;
  static SieveBasis Load(ByteReader& in);

 private:
  SieveBasisKind kind_ = SieveBasisKind::kLinear;
  int input_dim_ = 0;
  int output_dim_ = 0;
  double lengthscale_ = 0.0;
  RowMatrix weights_t_;  // d x L: x * weights_t_ is W x for every row
  Eigen::RowVectorXd offsets_;  // 1 x L
  kernels::RowProjection projection_f_;  // float32 W and b for ApplyFloat32 (rff, relu)
  bool prepared_f_ = false;
};

/// Median of pairwise Euclidean distances over at most max_rows rows drawn with the seed.
double MedianPairwiseDistance(RowsRef rows, int max_rows, uint64_t seed);

}  // namespace evb
