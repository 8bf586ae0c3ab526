#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/base/types.h"

namespace evb::kernels {

/// x W + b for every row x of a float32 matrix, W (d x F) and b (F) fixed: the random-feature
/// projections of the rff and relu sieve bases (core/estimators/sieve_basis.h) and the dense
/// layers of the float32 networks (core/nn/mlp_float32.h), with no GEMM.
///
/// Row-stable like TriangularRowNorms: each output is x_0 W_0j, then one fused multiply-add a
/// k in order, then + b_j, whatever rows share the call, so a row's outputs are bit-identical
/// alone and in any batch. W and b are kept padded to whole vector registers; a tile of up to six
/// rows and four registers of columns keeps its sums in registers while W streams past.
///
/// Threading: const methods are safe for concurrent callers.
class RowProjection {
 public:
  RowProjection() = default;
  /// weights_t: d x F (x * weights_t is W x for a row x); offsets: F.
  RowProjection(const Eigen::Ref<const RowMatrixF>& weights_t, const Eigen::Ref<const Eigen::RowVectorXf>& offsets);

  Eigen::Index input_dim() const { return d_; }
  Eigen::Index output_dim() const { return f_; }
  /// Floats per output row Apply writes (F rounded up to whole vector registers).
  Eigen::Index padded_output_dim() const { return width_; }

  /// out row r = x.row(r) W + b for the n rows of x (d floats each, `x_stride` apart); out rows
  /// are `out_stride` >= padded_output_dim() floats apart, and the padding columns are written
  /// (with b's padding, zero).
  void Apply(const float* x, Eigen::Index n, Eigen::Index x_stride, float* out, Eigen::Index out_stride) const;

 private:
  Eigen::Index d_ = 0, f_ = 0, width_ = 0;
  std::vector<float, Eigen::aligned_allocator<float>> weights_;  // d x width_, row-major
  std::vector<float, Eigen::aligned_allocator<float>> offsets_;  // width_
};

}  // namespace evb::kernels
