#include "learning/rl/float_mlp.h"

#include <cmath>
#include <string>
#include <utility>

#include "core/base/check.h"
#include "core/base/random.h"

namespace evb::rl {

namespace {

// "FMLP" little-endian: the record tag written by Save
constexpr uint32_t kFloatMlpTag = 0x504c4d46;
constexpr int kMaxWidth = 1 << 16;
constexpr int kMaxLayers = 64;

}  // namespace

FloatMlp::FloatMlp(std::vector<int> sizes) : sizes_(std::move(sizes)) {
  EVB_THROW_UNLESS(sizes_.size() >= 2 && static_cast<int>(sizes_.size()) <= kMaxLayers + 1,
                   "a float MLP needs between 2 and " << kMaxLayers + 1 << " layer sizes, got "
                                                      << sizes_.size());
  for (size_t i = 0; i < sizes_.size(); ++i)
    EVB_THROW_UNLESS(sizes_[i] >= 1 && sizes_[i] <= kMaxWidth,
                     "float MLP layer size " << i << " is " << sizes_[i] << ", expected 1.." << kMaxWidth);
  Layout();
}

void FloatMlp::Layout() {
  offsets_.assign(num_layers(), 0);
  Eigen::Index n = 0;
  for (int l = 0; l < num_layers(); ++l) {
    offsets_[l] = n;
    n += static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1] + sizes_[l + 1];
  }
  params_ = FloatVector::Zero(n);
}

void FloatMlp::Initialize(uint64_t seed, float output_scale) {
  EVB_THROW_UNLESS(std::isfinite(output_scale), "output scale must be finite, got " << output_scale);
  Rng rng(seed);
  for (int l = 0; l < num_layers(); ++l) {
    // U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases alike
    const double bound = (l + 1 == num_layers() ? output_scale : 1.0) / std::sqrt(sizes_[l]);
    const Eigen::Index count = static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1] + sizes_[l + 1];
    for (Eigen::Index i = 0; i < count; ++i)
      params_[offsets_[l] + i] = static_cast<float>(bound * (2.0 * Uniform01(rng) - 1.0));
  }
}

void FloatMlp::SetParams(const FloatVector& params) {
  EVB_THROW_UNLESS(params.size() == params_.size(),
                   "float MLP has " << params_.size() << " parameters, got " << params.size());
  EVB_THROW_UNLESS(params.allFinite(), "float MLP parameters must be finite");
  params_ = params;
}

Eigen::Map<const Eigen::MatrixXf> FloatMlp::weight(int l) const {
  return {params_.data() + offsets_[l], sizes_[l], sizes_[l + 1]};
}

Eigen::Map<const Eigen::VectorXf> FloatMlp::bias(int l) const {
  return {params_.data() + offsets_[l] + static_cast<Eigen::Index>(sizes_[l]) * sizes_[l + 1], sizes_[l + 1]};
}

const FloatRows& FloatMlp::Forward(const Eigen::Ref<const FloatRows>& x, FloatMlpWorkspace& ws) const {
  EVB_THROW_UNLESS(num_layers() > 0, "forward pass through an empty float MLP");
  EVB_THROW_UNLESS(x.cols() == input_dim(),
                   "float MLP input has " << x.cols() << " columns, expected " << input_dim());
  const int layers = num_layers();
  ws.h.resize(layers + 1);
  ws.h[0] = x;
  for (int l = 0; l < layers; ++l) {
    // h_l = relu(h_{l-1} W_l + 1 b_l^T); the last layer stays linear
    FloatRows& out = ws.h[l + 1];
    out.noalias() = ws.h[l] * weight(l);
    out.rowwise() += bias(l).transpose();
    if (l + 1 < layers) out = out.cwiseMax(0.0f);
  }
  return ws.h[layers];
}

void FloatMlp::Backward(FloatMlpWorkspace& ws, const Eigen::Ref<const FloatRows>& d_output, FloatVector* grad,
                        FloatRows* d_input) const {
  const int layers = num_layers();
  EVB_THROW_UNLESS(layers > 0 && static_cast<int>(ws.h.size()) == layers + 1,
                   "float MLP backward pass without a matching forward pass");
  const Eigen::Index n = ws.h[0].rows();
  EVB_THROW_UNLESS(d_output.rows() == n && d_output.cols() == output_dim(),
                   "float MLP output gradient is " << d_output.rows() << " x " << d_output.cols()
                                                   << ", expected " << n << " x " << output_dim());
  if (grad != nullptr) grad->resize(params_.size());
  ws.delta.resize(layers);
  ws.delta[layers - 1] = d_output;  // linear output layer
  for (int l = layers - 1; l >= 0; --l) {
    const FloatRows& delta = ws.delta[l];
    const Eigen::Index in = sizes_[l], out = sizes_[l + 1];
    if (grad != nullptr) {
      // dW_l = h_{l-1}^T delta_l, db_l = 1^T delta_l
      Eigen::Map<Eigen::MatrixXf> dw(grad->data() + offsets_[l], in, out);
      Eigen::Map<Eigen::VectorXf> db(grad->data() + offsets_[l] + in * out, out);
      dw.noalias() = ws.h[l].transpose() * delta;
      db.noalias() = delta.colwise().sum().transpose();
    }
    if (l > 0) {
      // delta_{l-1} = (delta_l W_l^T) .* relu'(h_{l-1}), the derivative read off the output's sign
      ws.delta[l - 1].noalias() = delta * weight(l).transpose();
      ws.delta[l - 1] = (ws.h[l].array() > 0.0f).select(ws.delta[l - 1], 0.0f);
    } else if (d_input != nullptr) {
      d_input->noalias() = delta * weight(0).transpose();
    }
  }
}

void FloatMlp::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kFloatMlpTag);
  out.Put<uint32_t>(static_cast<uint32_t>(sizes_.size()));
  for (int s : sizes_) out.Put<uint32_t>(static_cast<uint32_t>(s));
  out.Put<uint64_t>(static_cast<uint64_t>(params_.size()));
  for (Eigen::Index i = 0; i < params_.size(); ++i) out.Put<float>(params_[i]);
}

FloatMlp FloatMlp::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kFloatMlpTag) throw FormatError("corrupt: float MLP record tag not found");
  const uint32_t count = in.Get<uint32_t>();
  if (count < 2 || count > static_cast<uint32_t>(kMaxLayers + 1))
    throw FormatError("corrupt: float MLP layer size count " + std::to_string(count));
  std::vector<int> sizes(count);
  for (auto& s : sizes) {
    const uint32_t v = in.Get<uint32_t>();
    if (v < 1 || v > static_cast<uint32_t>(kMaxWidth))
      throw FormatError("corrupt: float MLP layer width " + std::to_string(v));
    s = static_cast<int>(v);
  }
  FloatMlp m(std::move(sizes));
  const uint64_t n = in.Get<uint64_t>();
  if (n != static_cast<uint64_t>(m.params_.size()))
    throw FormatError("corrupt: float MLP stores " + std::to_string(n) + " parameters, its layers need " +
                      std::to_string(m.params_.size()));
  if (n > in.remaining() / sizeof(float)) throw FormatError("truncated: float MLP parameters");
  for (Eigen::Index i = 0; i < m.params_.size(); ++i) m.params_[i] = in.Get<float>();
  if (!m.params_.allFinite()) throw FormatError("corrupt: non-finite float MLP parameter");
  return m;
}

void PolyakAverage(const FloatVector& source, float rate, Eigen::Ref<FloatVector> target) {
  EVB_THROW_UNLESS(source.size() == target.size(),
                   "Polyak averaging of " << source.size() << " into " << target.size() << " parameters");
  EVB_THROW_UNLESS(rate >= 0.0f && rate <= 1.0f, "Polyak rate must be in [0, 1], got " << rate);
  target = (1.0f - rate) * target + rate * source;
}

}  // namespace evb::rl
