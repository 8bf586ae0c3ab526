#pragma once

#include <vector>

#include "core/base/types.h"
#include "core/kernels/row_projection.h"
#include "core/nn/mlp.h"

namespace evb::nn {

/// The forward pass of an Mlp in float32, row-stable: each dense layer is a
/// kernels::RowProjection (one fused multiply-add chain an output, in a fixed order) and each
/// activation is elementwise, so a row's outputs are bit-identical alone and in any batch, with
/// no padding to a GEMM tile. Built from a fitted Mlp (its float64 weights rounded once); scoring
/// only, no gradients (RED's float32 scoring, core/estimators/red.h).
///
/// Threading: Forward is const and safe for concurrent callers, each with its own workspace.
class MlpFloat32 {
 public:
  MlpFloat32() = default;
  explicit MlpFloat32(const Mlp& net);

  int input_dim() const { return input_dim_; }
  int output_dim() const { return output_dim_; }

  /// Per-call buffers (one per thread), reused across calls of the same batch size.
  struct Workspace {
    std::vector<RowMatrixF> h;  // layer outputs, rows padded to whole registers
  };
  /// The outputs for the n rows of x (input_dim() floats each, `stride` apart): a reference into
  /// ws (n rows, at least output_dim() columns; the columns past output_dim() are padding).
  const RowMatrixF& Forward(const float* x, Eigen::Index n, Eigen::Index stride, Workspace& ws) const;

 private:
  int input_dim_ = 0, output_dim_ = 0;
  std::vector<kernels::RowProjection> layers_;
  std::vector<Activation> activations_;
  float leaky_slope_ = 0.0f;
};

}  // namespace evb::nn
