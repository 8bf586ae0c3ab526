#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "core/base/serialize.h"
#include "core/base/types.h"

namespace evb::nn {

/// Elementwise nonlinearity applied after a dense layer.
enum class Activation : uint8_t {
  kLinear = 0,     ///< identity (output layers)
  kRelu = 1,       ///< max(0, z)
  kLeakyRelu = 2,  ///< z if z > 0 else slope * z (slope in [0, 1], shared by the network)
  kTanh = 3,       ///< tanh(z)
};

/// Name used in descriptions ("linear", "relu", "leaky_relu", "tanh").
std::string ActivationName(Activation a);

/// Per-sample buffers of one forward/backward pass. Owned by the caller so that a const Mlp can
/// be evaluated by many threads at once (one workspace per thread) and so that repeated passes
/// with the same batch size do not allocate.
struct MlpWorkspace {
  /// h[0] is a copy of the input, h[l] the output of layer l (after its activation).
  std::vector<RowMatrix> h;
  /// Backward / tangent scratch, one buffer per layer.
  std::vector<RowMatrix> delta;
};

/// A dense multilayer perceptron on Eigen, batched with rows = samples.
///
/// Layer l maps h_{l-1} (n x sizes[l-1]) to h_l = act_l(h_{l-1} W_l + 1 b_l^T), W_l of shape
/// sizes[l-1] x sizes[l]. Every pass is one GEMM per layer; there are no per-sample loops.
///
/// Parameters live in one flat vector, layer by layer: W_1 (column-major, i.e. the fan-in weights
/// of output unit 0, then of unit 1, ...), b_1, W_2, b_2, ... Gradients use the same order, so
/// params() / SetParams() / Backward() compose directly with flat optimisers (Adam, TRPO's
/// conjugate gradient and line search).
///
/// Threading: everything const (Forward, Backward, Tangent with a caller-owned workspace) is safe
/// for concurrent callers; Initialize / SetParams / Load are not.
class Mlp {
 public:
  /// Largest layer count and width accepted (by the constructor and by Load).
  static constexpr int kMaxLayers = 64;
  static constexpr int kMaxWidth = 1 << 16;
  /// TensorFlow's tf.nn.leaky_relu default slope (what RED's release used).
  static constexpr double kDefaultLeakySlope = 0.2;

  /// An empty network (num_layers() == 0), to be filled by Load.
  Mlp() = default;
  /// sizes = {input, hidden..., output} (at least 2 entries); one activation per layer
  /// (sizes.size() - 1 of them). Parameters start at zero: call Initialize or SetParams.
  /// Throws InputError for bad sizes, a count mismatch or a slope outside [0, 1].
  Mlp(std::vector<int> sizes, std::vector<Activation> activations,
      double leaky_slope = kDefaultLeakySlope);

  /// Glorot/Xavier-uniform weights W ~ U(-a, a), a = sqrt(6 / (fan_in + fan_out)), zero biases:
  /// tf.layers.dense's default, which RED's release used for both of its networks.
  void InitializeGlorotUniform(uint64_t seed);
  /// OpenAI-baselines "normc" weights (each unit's fan-in vector is Gaussian rescaled to norm
  /// `scale`), zero biases; the last layer uses output_scale (baselines' policies: 1.0 hidden,
  /// 0.01 policy output, 1.0 value output).
  void InitializeNormc(uint64_t seed, double scale, double output_scale);

  /// Number of dense layers (0 for an empty network).
  int num_layers() const { return static_cast<int>(activations_.size()); }
  /// Input width sizes().front() (0 when empty).
  int input_dim() const { return sizes_.empty() ? 0 : sizes_.front(); }
  /// Output width sizes().back() (0 when empty).
  int output_dim() const { return sizes_.empty() ? 0 : sizes_.back(); }
  /// {input, hidden..., output}.
  const std::vector<int>& sizes() const { return sizes_; }
  /// One activation per layer.
  const std::vector<Activation>& activations() const { return activations_; }
  /// Slope of every kLeakyRelu layer.
  double leaky_slope() const { return leaky_slope_; }
  /// Total parameter count (length of params()).
  Eigen::Index num_params() const { return params_.size(); }

  /// The flat parameter vector (layout in the class comment).
  const Vector& params() const { return params_; }
  /// Replaces all parameters; throws InputError on a length mismatch or a non-finite entry.
  void SetParams(const Eigen::Ref<const Vector>& params);
  /// Writable view of the flat parameters (fixed length), for in-place optimiser steps.
  Eigen::Map<Vector> mutable_params() { return {params_.data(), params_.size()}; }
  /// Views of layer l's weights (sizes[l] x sizes[l+1]) and biases, l in [0, num_layers()).
  Eigen::Map<const Matrix> weight(int l) const;
  Eigen::Map<const Vector> bias(int l) const;
  Eigen::Map<Matrix> mutable_weight(int l);
  Eigen::Map<Vector> mutable_bias(int l);
  /// Offset of layer l's weights in the flat vector (its biases follow the weights).
  Eigen::Index param_offset(int l) const { return offsets_[l]; }

  /// Batched forward pass of x (n x input_dim()); fills ws and returns the output (n x
  /// output_dim()), a reference into ws valid until ws is reused.
  const RowMatrix& Forward(RowsRef x, MlpWorkspace& ws) const;
  /// Convenience forward pass with its own workspace.
  RowMatrix Forward(RowsRef x) const;

  /// Reverse mode after Forward(x, ws): given d_output = dL/dy (n x output_dim()), writes dL/dtheta
  /// into grad (num_params(), same order as params(); overwritten, not accumulated) and, when
  /// d_input is not null, dL/dx (n x input_dim()) into it. The loss is whatever d_output encodes
  /// (e.g. a mean over the batch must already be divided into d_output).
  void Backward(MlpWorkspace& ws, RowsRef d_output, Eigen::Ref<Vector> grad,
                RowMatrix* d_input = nullptr) const;

  /// Forward mode after Forward(x, ws): the directional derivative dy = J_theta(x) * direction
  /// (n x output_dim()) for a flat parameter direction (num_params()). With Backward this gives
  /// Jacobian-vector and Gauss-Newton / Fisher-vector products (J^T M J v) for TRPO.
  void Tangent(MlpWorkspace& ws, const Eigen::Ref<const Vector>& direction, RowMatrix& d_output) const;

  /// Appends a tagged, self-describing record (sizes, activations, slope, parameters).
  void Save(ByteWriter& out) const;
  /// Reads what Save wrote; throws FormatError for a wrong tag, implausible sizes, an unknown
  /// activation, a bad slope, a parameter count mismatch, non-finite parameters or truncation.
  static Mlp Load(ByteReader& in);

  /// Same architecture and bit-identical parameters.
  bool operator==(const Mlp& other) const;

 private:
  void Layout();
  void ApplyActivation(int l, RowMatrix& h) const;
  /// delta := delta .* act_l'(h_l), with h_l the layer's output.
  void MultiplyDerivative(int l, const RowMatrix& h, RowMatrix& delta) const;

  std::vector<int> sizes_;
  std::vector<Activation> activations_;
  double leaky_slope_ = kDefaultLeakySlope;
  std::vector<Eigen::Index> offsets_;
  Vector params_;
};

}  // namespace evb::nn
