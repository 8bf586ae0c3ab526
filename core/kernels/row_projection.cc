#include "core/kernels/row_projection.h"

#include <algorithm>
#include <iterator>

#include "core/base/check.h"
#include "core/kernels/register_tile.h"

namespace evb::kernels {

namespace {
using namespace detail;  // the tile sizes, Packet, ei (core/kernels/register_tile.h)

// out[r][c0 + j] for the tile's Rows rows and Packets registers of columns from c0: the chain
// over k (detail::MultiplyAddTile), then + b_j
template <int Rows, int Packets>
void Tile(const float* x, Eigen::Index x_stride, const float* w, Eigen::Index width, Eigen::Index d,
          const float* b, float* out, Eigen::Index out_stride) {
  Packet acc[Rows][Packets];
  detail::MultiplyAddTile<Rows, Packets>(x, x_stride, w, width, d, acc);
#pragma GCC unroll 8
  for (int r = 0; r < Rows; ++r)
#pragma GCC unroll 4
    for (int v = 0; v < Packets; ++v)
      ei::pstoreu(out + r * out_stride + v * kLanes, ei::padd(acc[r][v], ei::pload<Packet>(b + v * kLanes)));
}

// one row tile across every column: panels of kPanelPackets registers, the last as wide as left
template <int Rows>
void RowTile(const float* x, Eigen::Index x_stride, const float* w, Eigen::Index width, Eigen::Index d,
           const float* b, float* out, Eigen::Index out_stride) {
  for (Eigen::Index c = 0; c < width;) {
    const auto packets = static_cast<int>(std::min<Eigen::Index>(kPanelPackets, (width - c) / kLanes));
    switch (packets) {
      case 1:
        Tile<Rows, 1>(x, x_stride, w + c, width, d, b + c, out + c, out_stride);
        break;
      case 2:
        Tile<Rows, 2>(x, x_stride, w + c, width, d, b + c, out + c, out_stride);
        break;
      case 3:
        if constexpr (kPanelPackets >= 3) Tile<Rows, 3>(x, x_stride, w + c, width, d, b + c, out + c, out_stride);
        break;
      default:
        if constexpr (kPanelPackets >= 4) Tile<Rows, 4>(x, x_stride, w + c, width, d, b + c, out + c, out_stride);
        break;
    }
    c += packets * kLanes;
  }
}
static_assert(kPanelPackets == 2 || kPanelPackets == 4, "RowTile's switch covers panels of 1 to 4 registers");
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
  const float* b = offsets_.data();
  Eigen::Index r = 0;
  for (; r + kTileRows <= n; r += kTileRows)
    RowTile<kTileRows>(x + r * x_stride, x_stride, w, width_, d_, b, out + r * out_stride, out_stride);
  // the rest, in a tile of its height (the same chains: the same bits)
  using RowsFn = void (*)(const float*, Eigen::Index, const float*, Eigen::Index, Eigen::Index, const float*, float*,
                          Eigen::Index);
  static constexpr RowsFn kRest[] = {nullptr, &RowTile<1>, &RowTile<2>, &RowTile<3>, &RowTile<4>, &RowTile<5>};
  static_assert(std::size(kRest) == kTileRows, "kRest covers the remainders of a tile");
  if (r < n) kRest[n - r](x + r * x_stride, x_stride, w, width_, d_, b, out + r * out_stride, out_stride);
}

}  // namespace evb::kernels
