#include "core/nn/mlp_float32.h"

#include <cmath>

#include "core/base/check.h"

namespace evb::nn {

MlpFloat32::MlpFloat32(const Mlp& net)
    : input_dim_(net.input_dim()),
      output_dim_(net.output_dim()),
      activations_(net.activations()),
      leaky_slope_(static_cast<float>(net.leaky_slope())) {
  EVB_DEMAND(net.num_layers() > 0);
  for (int l = 0; l < net.num_layers(); ++l) {
    // Mlp's W_l is fan-in x fan-out (h W + b): the projection's weights_t as they are
    const RowMatrixF w = net.weight(l).cast<float>();
    const Eigen::RowVectorXf b = net.bias(l).transpose().cast<float>();
    layers_.emplace_back(w, b);
  }
}

const RowMatrixF& MlpFloat32::Forward(const float* x, Eigen::Index n, Eigen::Index stride, Workspace& ws) const {
  EVB_DEMAND(!layers_.empty());
  ws.h.resize(layers_.size());
  const float* in = x;
  Eigen::Index in_stride = stride;
  for (size_t l = 0; l < layers_.size(); ++l) {
    const kernels::RowProjection& layer = layers_[l];
    RowMatrixF& out = ws.h[l];
    out.resize(n, layer.padded_output_dim());
    layer.Apply(in, n, in_stride, out.data(), out.cols());
    // elementwise, on the real columns (the padding stays 0 + b's padding = 0)
    auto z = out.leftCols(layer.output_dim()).array();
    switch (activations_[l]) {
      case Activation::kLinear:
        break;
      case Activation::kRelu:
        z = z.max(0.0f);
        break;
      case Activation::kLeakyRelu:
        z = z.max(leaky_slope_ * z);
        break;
      case Activation::kTanh:
        for (Eigen::Index r = 0; r < n; ++r)
          for (Eigen::Index j = 0; j < layer.output_dim(); ++j) out(r, j) = std::tanh(out(r, j));
        break;
    }
    in = out.data();
    in_stride = out.cols();
  }
  return ws.h.back();
}

}  // namespace evb::nn
