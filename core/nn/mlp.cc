#include "core/nn/mlp.h"

#include <cmath>
#include <numbers>
#include <random>
#include <utility>

#include "core/base/check.h"
#include "core/base/random.h"

namespace evb::nn {

namespace {

// "MLP1" little-endian: the record tag written by Save
constexpr uint32_t kMlpTag = 0x31504c4d;

bool ValidActivation(uint8_t code) { return code <= static_cast<uint8_t>(Activation::kTanh); }

}  // namespace

std::string ActivationName(Activation a) {
  switch (a) {
    case Activation::kLinear: return "linear";
    case Activation::kRelu: return "relu";
    case Activation::kLeakyRelu: return "leaky_relu";
    case Activation::kTanh: return "tanh";
  }
  return "unknown";
}

Mlp::Mlp(std::vector<int> sizes, std::vector<Activation> activations, double leaky_slope)
    : sizes_(std::move(sizes)), activations_(std::move(activations)), leaky_slope_(leaky_slope) {
  EVB_THROW_UNLESS(sizes_.size() >= 2 && static_cast<int>(sizes_.size()) <= kMaxLayers + 1,
                   "an MLP needs between 2 and " << kMaxLayers + 1 << " layer sizes, got "
                                                 << sizes_.size());
  EVB_THROW_UNLESS(activations_.size() + 1 == sizes_.size(),
                   "an MLP with " << sizes_.size() << " layer sizes needs " << sizes_.size() - 1
                                  << " activations, got " << activations_.size());
  for (size_t i = 0; i < sizes_.size(); ++i)
    EVB_THROW_UNLESS(sizes_[i] >= 1 && sizes_[i] <= kMaxWidth,
                     "MLP layer size " << i << " is " << sizes_[i] << ", expected 1.." << kMaxWidth);
  for (Activation a : activations_)
    EVB_THROW_UNLESS(ValidActivation(static_cast<uint8_t>(a)), "unknown MLP activation code "
                                                                   << static_cast<int>(a));
  EVB_THROW_UNLESS(std::isfinite(leaky_slope_) && leaky_slope_ >= 0.0 && leaky_slope_ <= 1.0,
                   "leaky ReLU slope must be in [0, 1], got " << leaky_slope_);
  Layout();
}

void Mlp::Layout() {
  offsets_.assign(activations_.size(), 0);
  Eigen::Index n = 0;
  for (size_t l = 0; l < activations_.size(); ++l) {
    offsets_[l] = n;
    n += static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1] + sizes_[l + 1];
  }
  params_ = Vector::Zero(n);
}

void Mlp::InitializeGlorotUniform(uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (int l = 0; l < num_layers(); ++l) {
    // glorot-uniform: U(-a, a), a = sqrt(6 / (fan_in + fan_out)); biases zero
    const double a = std::sqrt(6.0 / static_cast<double>(sizes_[l] + sizes_[l + 1]));
    auto w = mutable_weight(l);
    for (Eigen::Index j = 0; j < w.cols(); ++j)
      for (Eigen::Index i = 0; i < w.rows(); ++i) w(i, j) = a * (2.0 * Uniform01(rng) - 1.0);
    mutable_bias(l).setZero();
  }
}

void Mlp::InitializeNormc(uint64_t seed, double scale, double output_scale) {
  EVB_THROW_UNLESS(std::isfinite(scale) && std::isfinite(output_scale),
                   "normc scales must be finite, got " << scale << " and " << output_scale);
  std::mt19937_64 rng(seed);
  for (int l = 0; l < num_layers(); ++l) {
    // normc: gaussian fan-in vector of each output unit rescaled to the given norm
    const double s = l + 1 == num_layers() ? output_scale : scale;
    auto w = mutable_weight(l);
    for (Eigen::Index j = 0; j < w.cols(); ++j) {
      for (Eigen::Index i = 0; i < w.rows(); ++i) w(i, j) = StandardNormal(rng);
      w.col(j) *= s / w.col(j).norm();
    }
    mutable_bias(l).setZero();
  }
}

void Mlp::SetParams(const Eigen::Ref<const Vector>& params) {
  EVB_THROW_UNLESS(params.size() == params_.size(), "MLP has " << params_.size()
                                                               << " parameters, got " << params.size());
  EVB_THROW_UNLESS(params.allFinite(), "MLP parameters must be finite");
  params_ = params;
}

Eigen::Map<const Matrix> Mlp::weight(int l) const {
  EVB_DEMAND(l >= 0 && l < num_layers());
  return {params_.data() + offsets_[l], sizes_[l], sizes_[l + 1]};
}

Eigen::Map<const Vector> Mlp::bias(int l) const {
  EVB_DEMAND(l >= 0 && l < num_layers());
  return {params_.data() + offsets_[l] + static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1],
          sizes_[l + 1]};
}

Eigen::Map<Matrix> Mlp::mutable_weight(int l) {
  EVB_DEMAND(l >= 0 && l < num_layers());
  return {params_.data() + offsets_[l], sizes_[l], sizes_[l + 1]};
}

Eigen::Map<Vector> Mlp::mutable_bias(int l) {
  EVB_DEMAND(l >= 0 && l < num_layers());
  return {params_.data() + offsets_[l] + static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1],
          sizes_[l + 1]};
}

void Mlp::ApplyActivation(int l, RowMatrix& h) const {
  switch (activations_[l]) {
    case Activation::kLinear: break;
    case Activation::kRelu: h = h.cwiseMax(0.0); break;
    // max(z, slope * z) is the leaky ReLU for slope in [0, 1]
    case Activation::kLeakyRelu: h.array() = h.array().max(leaky_slope_ * h.array()); break;
    case Activation::kTanh: h.array() = h.array().tanh(); break;
  }
}

void Mlp::MultiplyDerivative(int l, const RowMatrix& h, RowMatrix& delta) const {
  // derivatives from the layer's output: sign(h) = sign(z) for (leaky) ReLU, 1 - h^2 for tanh
  switch (activations_[l]) {
    case Activation::kLinear: break;
    case Activation::kRelu: delta.array() = (h.array() > 0.0).select(delta.array(), 0.0); break;
    case Activation::kLeakyRelu:
      delta.array() = (h.array() > 0.0).select(delta.array(), leaky_slope_ * delta.array());
      break;
    case Activation::kTanh: delta.array() *= 1.0 - h.array().square(); break;
  }
}

const RowMatrix& Mlp::Forward(RowsRef x, MlpWorkspace& ws) const {
  EVB_THROW_UNLESS(num_layers() > 0, "forward pass through an empty MLP");
  EVB_THROW_UNLESS(x.cols() == input_dim(), "MLP input has " << x.cols() << " columns, expected "
                                                             << input_dim());
  const int layers = num_layers();
  ws.h.resize(layers + 1);
  ws.h[0] = x;
  for (int l = 0; l < layers; ++l) {
    // h_l = act(h_{l-1} W_l + 1 b_l^T): one GEMM per layer
    RowMatrix& out = ws.h[l + 1];
    out.noalias() = ws.h[l] * weight(l);
    out.rowwise() += bias(l).transpose();
    ApplyActivation(l, out);
  }
  return ws.h[layers];
}

RowMatrix Mlp::Forward(RowsRef x) const {
  MlpWorkspace ws;
  Forward(x, ws);
  return std::move(ws.h.back());
}

void Mlp::Backward(MlpWorkspace& ws, RowsRef d_output, Eigen::Ref<Vector> grad,
                   RowMatrix* d_input) const {
  const int layers = num_layers();
  EVB_THROW_UNLESS(layers > 0 && static_cast<int>(ws.h.size()) == layers + 1,
                   "MLP backward pass without a matching forward pass");
  const Eigen::Index n = ws.h[0].rows();
  EVB_THROW_UNLESS(d_output.rows() == n && d_output.cols() == output_dim(),
                   "MLP output gradient is " << d_output.rows() << " x " << d_output.cols()
                                             << ", expected " << n << " x " << output_dim());
  EVB_THROW_UNLESS(grad.size() == num_params(), "MLP gradient has " << grad.size()
                                                                    << " entries, expected "
                                                                    << num_params());
  ws.delta.resize(layers);
  // delta_L = dL/dy .* act_L'
  ws.delta[layers - 1] = d_output;
  MultiplyDerivative(layers - 1, ws.h[layers], ws.delta[layers - 1]);
  for (int l = layers - 1; l >= 0; --l) {
    // dW_l = h_{l-1}^T delta_l, db_l = 1^T delta_l
    const RowMatrix& delta = ws.delta[l];
    const Eigen::Index in = sizes_[l], out = sizes_[l + 1];
    Eigen::Map<Matrix> dw(grad.data() + offsets_[l], in, out);
    Eigen::Map<Vector> db(grad.data() + offsets_[l] + in * out, out);
    dw.noalias() = ws.h[l].transpose() * delta;
    db.noalias() = delta.colwise().sum().transpose();
    // delta_{l-1} = (delta_l W_l^T) .* act_{l-1}'
    if (l > 0) {
      ws.delta[l - 1].noalias() = delta * weight(l).transpose();
      MultiplyDerivative(l - 1, ws.h[l], ws.delta[l - 1]);
    } else if (d_input != nullptr) {
      d_input->noalias() = delta * weight(0).transpose();
    }
  }
}

void Mlp::Tangent(MlpWorkspace& ws, const Eigen::Ref<const Vector>& direction,
                  RowMatrix& d_output) const {
  const int layers = num_layers();
  EVB_THROW_UNLESS(layers > 0 && static_cast<int>(ws.h.size()) == layers + 1,
                   "MLP tangent pass without a matching forward pass");
  EVB_THROW_UNLESS(direction.size() == num_params(), "MLP direction has " << direction.size()
                                                                          << " entries, expected "
                                                                          << num_params());
  ws.delta.resize(layers);
  for (int l = 0; l < layers; ++l) {
    // t_l = (t_{l-1} W_l + h_{l-1} V_l + 1 v_l^T) .* act_l', with t_0 = 0 (fixed input)
    const Eigen::Index in = sizes_[l], out = sizes_[l + 1];
    Eigen::Map<const Matrix> v(direction.data() + offsets_[l], in, out);
    Eigen::Map<const Vector> vb(direction.data() + offsets_[l] + in * out, out);
    RowMatrix& t = ws.delta[l];
    t.noalias() = ws.h[l] * v;
    if (l > 0) t.noalias() += ws.delta[l - 1] * weight(l);
    t.rowwise() += vb.transpose();
    MultiplyDerivative(l, ws.h[l + 1], t);
  }
  d_output = ws.delta[layers - 1];
}

void Mlp::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kMlpTag);
  out.Put<uint32_t>(static_cast<uint32_t>(activations_.size()));
  for (int s : sizes_) out.Put<uint32_t>(static_cast<uint32_t>(s));
  for (Activation a : activations_) out.Put<uint8_t>(static_cast<uint8_t>(a));
  out.Put<double>(leaky_slope_);
  out.Put<uint64_t>(static_cast<uint64_t>(params_.size()));
  for (Eigen::Index i = 0; i < params_.size(); ++i) out.Put<double>(params_[i]);
}

Mlp Mlp::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kMlpTag) throw FormatError("corrupt: MLP record tag not found");
  const uint32_t layers = in.Get<uint32_t>();
  if (layers < 1 || layers > static_cast<uint32_t>(kMaxLayers))
    throw FormatError("corrupt: MLP layer count " + std::to_string(layers));
  Mlp m;
  m.sizes_.resize(layers + 1);
  for (auto& s : m.sizes_) {
    const uint32_t v = in.Get<uint32_t>();
    if (v < 1 || v > static_cast<uint32_t>(kMaxWidth))
      throw FormatError("corrupt: MLP layer width " + std::to_string(v));
    s = static_cast<int>(v);
  }
  m.activations_.resize(layers);
  for (auto& a : m.activations_) {
    const uint8_t code = in.Get<uint8_t>();
    if (!ValidActivation(code))
      throw FormatError("corrupt: unknown MLP activation code " + std::to_string(code));
    a = static_cast<Activation>(code);
  }
  m.leaky_slope_ = in.Get<double>();
  if (!(std::isfinite(m.leaky_slope_) && m.leaky_slope_ >= 0.0 && m.leaky_slope_ <= 1.0))
    throw FormatError("corrupt: MLP leaky ReLU slope out of [0, 1]");
  m.Layout();
  const uint64_t count = in.Get<uint64_t>();
  if (count != static_cast<uint64_t>(m.params_.size()))
    throw FormatError("corrupt: MLP stores " + std::to_string(count) + " parameters, its layers need " +
                      std::to_string(m.params_.size()));
  if (count > in.remaining() / sizeof(double))
    throw FormatError("truncated: MLP parameters exceed the bytes left");
  for (Eigen::Index i = 0; i < m.params_.size(); ++i) m.params_[i] = in.Get<double>();
  if (!m.params_.allFinite()) throw FormatError("corrupt: non-finite MLP parameter");
  return m;
}

bool Mlp::operator==(const Mlp& other) const {
  return sizes_ == other.sizes_ && activations_ == other.activations_ &&
         leaky_slope_ == other.leaky_slope_ && params_.size() == other.params_.size() &&
         (params_.array() == other.params_.array()).all();
}

}  // namespace evb::nn
