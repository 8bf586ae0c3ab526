#include "core/kernels/triangular_row_norms.h"

#include <algorithm>
#include <cmath>
#include <iterator>

#include "core/base/check.h"
#include "core/kernels/register_tile.h"

namespace evb::kernels {

namespace {
using namespace detail;  // the tile sizes, Packet, ei (core/kernels/register_tile.h)
}  // namespace

TriangularRowNorms::TriangularRowNorms(const Eigen::Ref<const MatrixF>& upper) : p_(upper.rows()) {
  EVB_DEMAND(upper.rows() == upper.cols());
  // panels of kPanelPackets registers; the last one only as wide as the columns left (p = 257,
  // the sieve's 256 features and intercept, would otherwise spend a 64-column panel on one)
  Eigen::Index size = 0;
  for (Eigen::Index begin = 0; begin < p_;) {
    const auto packets = static_cast<int>(std::min<Eigen::Index>(kPanelPackets, (p_ - begin + kLanes - 1) / kLanes));
    const Eigen::Index end = begin + packets * kLanes;
    panel_offset_.push_back(size);
    panel_rows_.push_back(std::min(p_, end));
    panel_packets_.push_back(packets);
    size += panel_rows_.back() * packets * kLanes;
    begin = end;
  }
  data_.assign(static_cast<size_t>(size), 0.0f);
  Eigen::Index first = 0;  // the panel's first column
  for (size_t g = 0; g < panel_offset_.size(); ++g) {
    const Eigen::Index width = panel_packets_[g] * kLanes;
    float* panel = data_.data() + panel_offset_[g];
    for (Eigen::Index k = 0; k < panel_rows_[g]; ++k)
      for (Eigen::Index c = 0; c < width; ++c) {
        const Eigen::Index col = first + c;
        if (col < p_ && k <= col) panel[k * width + c] = upper(k, col);
      }
    first += width;
  }
}

namespace {
// one panel of Packets registers' width for a tile of Rows rows: z_rc = sum over k in order of
// x_rk U_kc (detail::MultiplyAddTile), then the squares of z into the rows' lanes (the padding
// columns are 0)
template <int Rows, int Packets>
void Panel(const float* x, Eigen::Index stride, const float* u, Eigen::Index rows, Packet (&squares)[Rows]) {
  Packet acc[Rows][Packets];
  detail::MultiplyAddTile<Rows, Packets>(x, stride, u, Packets * kLanes, rows, acc);
#pragma GCC unroll 8
  for (int r = 0; r < Rows; ++r)
#pragma GCC unroll 4
    for (int v = 0; v < Packets; ++v) squares[r] = ei::pmadd(acc[r][v], acc[r][v], squares[r]);
}
}  // namespace

template <int Rows>
void TriangularRowNorms::Tile(const float* x, Eigen::Index stride, double* out) const {
  Packet squares[Rows];
#pragma GCC unroll 8
  for (int r = 0; r < Rows; ++r) squares[r] = ei::pset1<Packet>(0.0f);
  // panel after panel: every row's squares are summed in the same order
  for (size_t g = 0; g < panel_offset_.size(); ++g) {
    const float* u = data_.data() + panel_offset_[g];
    const Eigen::Index rows = panel_rows_[g];
    switch (panel_packets_[g]) {
      case 1:
        Panel<Rows, 1>(x, stride, u, rows, squares);
        break;
      case 2:
        Panel<Rows, 2>(x, stride, u, rows, squares);
        break;
      case 3:
        if constexpr (kPanelPackets >= 3) Panel<Rows, 3>(x, stride, u, rows, squares);
        break;
      default:
        if constexpr (kPanelPackets >= 4) Panel<Rows, 4>(x, stride, u, rows, squares);
        break;
    }
  }
#pragma GCC unroll 8
  for (int r = 0; r < Rows; ++r) out[r] = static_cast<double>(std::sqrt(ei::predux(squares[r])));
}
static_assert(kPanelPackets == 2 || kPanelPackets == 4, "Tile's switch covers panels of 1 to 4 registers");

void TriangularRowNorms::Apply(const float* x, Eigen::Index n, Eigen::Index stride, double* out) const {
  EVB_DEMAND(!empty() && stride >= p_);
  Eigen::Index r = 0;
  for (; r + kTileRows <= n; r += kTileRows) Tile<kTileRows>(x + r * stride, stride, out + r);
  // the rest, in a tile of its height (the same chains: the same bits)
  using TileFn = void (TriangularRowNorms::*)(const float*, Eigen::Index, double*) const;
  static constexpr TileFn kRest[] = {nullptr,
                                     &TriangularRowNorms::Tile<1>,
                                     &TriangularRowNorms::Tile<2>,
                                     &TriangularRowNorms::Tile<3>,
                                     &TriangularRowNorms::Tile<4>,
                                     &TriangularRowNorms::Tile<5>};
  if (r < n) (this->*kRest[n - r])(x + r * stride, stride, out + r);
  static_assert(std::size(kRest) == kTileRows, "kRest covers the remainders of a tile");
}

}  // namespace evb::kernels
