#include "core/kernels/row_projection.h"

#include "core/base/check.h"

namespace evb::kernels {

namespace {
namespace ei = Eigen::internal;
using Packet = ei::packet_traits<float>::type;
constexpr int kLanes = ei::packet_traits<float>::size;
}  // namespace

RowProjection::RowProjection(const Eigen::Ref<const RowMatrixF>& weights_t,
                             const Eigen::Ref<const Eigen::RowVectorXf>& offsets)
    : d_(weights_t.rows()), f_(weights_t.cols()), width_((weights_t.cols() + kLanes - 1) / kLanes * kLanes) {
  EVB_DEMAND(offsets.size() == f_ && d_ >= 1);
  weights_.assign(static_cast<size_t>(d_ * width_), 0.0f);
  offsets_.assign(static_cast<size_t>(width_), 0.0f);
  for (Eigen::Index k = 0; k < d_; ++k)
    for (Eigen::Index j = 0; j < f_; ++j) weights_[k * width_ + j] = weights_t(k, j);
  for (Eigen::Index j = 0; j < f_; ++j) offsets_[j] = offsets[j];
}

void RowProjection::Apply(const float* x, Eigen::Index n, Eigen::Index x_stride, float* out,
                          Eigen::Index out_stride) const {
  EVB_DEMAND(out_stride >= width_);
  const float* w = weights_.data();
  for (Eigen::Index r = 0; r < n; ++r, x += x_stride, out += out_stride) {
    for (Eigen::Index j = 0; j < width_; j += kLanes) {
      Packet acc = ei::pmul(ei::pset1<Packet>(x[0]), ei::pload<Packet>(w + j));
      for (Eigen::Index k = 1; k < d_; ++k) acc = ei::pmadd(ei::pset1<Packet>(x[k]), ei::pload<Packet>(w + k * width_ + j), acc);
      ei::pstoreu(out + j, ei::padd(acc, ei::pload<Packet>(offsets_.data() + j)));
    }
  }
}

}  // namespace evb::kernels
