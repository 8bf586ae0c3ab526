#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "core/base/serialize.h"

namespace evb::rl {

/// Row-major float32 batch (rows = samples): what the off-policy learner computes in.
using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// Flat float32 parameter or gradient vector.
using FloatVector = Eigen::VectorXf;

/// Per-call buffers of a FloatMlp pass, owned by the caller (a const network serves many).
struct FloatMlpWorkspace {
  /// h[0] is the input, h[l] the output of layer l (after its activation).
  std::vector<FloatRows> h;
  /// Backward scratch, one per layer.
  std::vector<FloatRows> delta;
};

/// A float32 dense MLP with ReLU hidden layers and a linear output layer, batched (one GEMM per
/// layer). The off-policy learner's actor and critics; float32 halves memory traffic and doubles
/// the SIMD width of the double nn::Mlp, which the on-policy learners keep.
///
/// Parameters live in one flat vector, layer by layer: W_l (sizes[l] x sizes[l+1], column-major),
/// then b_l. Gradients use the same order, so Adam and Polyak averaging work on flat vectors.
///
/// Threading: const members with a caller-owned workspace are safe for concurrent callers.
class FloatMlp {
 public:
  /// An empty network, to be filled by Load.
  FloatMlp() = default;
  /// sizes = {input, hidden..., output}, each in [1, 65536], at least two entries; parameters
  /// start at zero. Throws InputError for bad sizes.
  explicit FloatMlp(std::vector<int> sizes);

  /// Weights and biases U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (the usual dense-layer default),
  /// the output layer's scaled by output_scale; drawn from a generator seeded with seed only.
  void Initialize(uint64_t seed, float output_scale = 1.0f);

  int num_layers() const { return static_cast<int>(sizes_.size()) - 1; }
  int input_dim() const { return sizes_.empty() ? 0 : sizes_.front(); }
  int output_dim() const { return sizes_.empty() ? 0 : sizes_.back(); }
  const std::vector<int>& sizes() const { return sizes_; }
  Eigen::Index num_params() const { return params_.size(); }

  /// The flat parameters (layout in the class comment).
  const FloatVector& params() const { return params_; }
  /// Writable flat parameters (optimiser steps, Polyak averaging); the length is fixed.
  Eigen::Map<FloatVector> mutable_params() { return {params_.data(), params_.size()}; }
  /// Replaces the parameters; InputError on a length mismatch or a non-finite value.
  void SetParams(const FloatVector& params);

  /// Forward pass of x (n x input_dim()); returns the output (n x output_dim()), a reference into
  /// ws valid until ws is reused. Throws InputError on a width mismatch.
  const FloatRows& Forward(const Eigen::Ref<const FloatRows>& x, FloatMlpWorkspace& ws) const;

  /// Reverse mode after Forward(x, ws): for d_output = dL/dy (n x output_dim()) writes dL/dtheta
  /// into *grad (resized, overwritten) when grad is not null, and dL/dx into *d_input when d_input
  /// is not null (the actor's gradient through a critic needs only the latter).
  void Backward(FloatMlpWorkspace& ws, const Eigen::Ref<const FloatRows>& d_output, FloatVector* grad,
                FloatRows* d_input) const;

  /// Appends a tagged record (sizes, parameters); Load throws FormatError on a bad record.
  void Save(ByteWriter& out) const;
  static FloatMlp Load(ByteReader& in);

 private:
  void Layout();
  Eigen::Map<const Eigen::MatrixXf> weight(int l) const;
  Eigen::Map<const Eigen::VectorXf> bias(int l) const;

  std::vector<int> sizes_;
  std::vector<Eigen::Index> offsets_;
  FloatVector params_;
};

/// target := (1 - rate) target + rate source (Polyak averaging of target networks); InputError
/// when the lengths differ or rate is outside [0, 1].
void PolyakAverage(const FloatVector& source, float rate, Eigen::Ref<FloatVector> target);

}  // namespace evb::rl
