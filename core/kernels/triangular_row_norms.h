#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/base/types.h"

namespace evb::kernels {

/// ||x_r U||_2 for every row x_r of a float32 matrix and a fixed upper triangular p x p matrix U:
/// the EVB sieve's Omega (U = (c L^-1)^T, core/estimators/sieve.h), half the multiply-adds of a
/// dense product, with no GEMM.
///
/// Row-stable: every row goes through the same instructions in the same order whatever rows
/// share the call and wherever it sits in them (each z_rc is one chain of fused multiply-adds
/// over k = 0, 1, ... in order; the squares are summed per row over fixed lanes), so a row's
/// Omega is bit-identical alone and in any batch without padding it to a tile (Eigen's GEMM
/// rounds by tile position: core/estimator.h). A call of one row costs one pass over U, not a
/// padded tile's GEMM with its packing.
///
/// U is packed once, by column panels of a few vector registers' width (the last only as wide as
/// the columns left); a panel keeps only the rows k that can be non-zero in its columns (k < the
/// panel's end), so the zero triangle is skipped a panel at a time. A tile of up to six rows keeps its panel's accumulators in registers.
///
/// Threading: const methods are safe for concurrent callers.
class TriangularRowNorms {
 public:
  TriangularRowNorms() = default;
  /// Packs U (p x p); entries below the diagonal are taken as zero.
  explicit TriangularRowNorms(const Eigen::Ref<const MatrixF>& upper);

  /// p (0 when empty).
  Eigen::Index dim() const { return p_; }
  bool empty() const { return p_ == 0; }
  /// Bytes of the packed U.
  size_t bytes() const { return data_.size() * sizeof(float); }

  /// out[r] = || x.row(r) U || for the n rows of x (row-major, p columns, rows `stride` floats
  /// apart), computed in float32 and widened.
  void Apply(const float* x, Eigen::Index n, Eigen::Index stride, double* out) const;

 private:
  template <int Rows>
  void Tile(const float* x, Eigen::Index stride, double* out) const;

  Eigen::Index p_ = 0;
  std::vector<float, Eigen::aligned_allocator<float>> data_;  // the panels, one after another
  std::vector<Eigen::Index> panel_offset_;                     // where panel g starts in data_
  std::vector<Eigen::Index> panel_rows_;                       // its rows k (its end, at most p)
  std::vector<int> panel_packets_;                             // its width in vector registers
};

}  // namespace evb::kernels
