#pragma once

// The inner loop both row-stable kernels share (row_projection.h, triangular_row_norms.h): a tile
// of Rows rows by Packets vector registers of columns, summed over k one fused multiply-add at a
// time in order, so every entry is the same chain whatever tile it is computed in.
#include <Eigen/Core>

namespace evb::kernels::detail {

namespace ei = Eigen::internal;
/// The widest float packet of this build (16 lanes with AVX-512, 8 with AVX2).
using Packet = ei::packet_traits<float>::type;
inline constexpr int kLanes = ei::packet_traits<float>::size;
/// Tile sizes: Rows x Packets accumulators, one register for the broadcast and Packets for W's
/// row: 6 x 4 + 4 + 1 = 29 of AVX-512's 32 registers, 6 x 2 + 2 + 1 = 15 of AVX2's 16.
inline constexpr int kPanelPackets = kLanes >= 16 ? 4 : 2;
inline constexpr int kTileRows = 6;

/// acc[r][v] = sum over k < depth, in order, of x[r * x_stride + k] * w[k * w_stride + v * kLanes]
/// (acc starts at zero; w 64-byte aligned at every row).
template <int Rows, int Packets>
inline void MultiplyAddTile(const float* x, Eigen::Index x_stride, const float* w, Eigen::Index w_stride,
                            Eigen::Index depth, Packet (&acc)[Rows][Packets]) {
#pragma GCC unroll 8
  for (int r = 0; r < Rows; ++r)
#pragma GCC unroll 4
    for (int v = 0; v < Packets; ++v) acc[r][v] = ei::pset1<Packet>(0.0f);
  for (Eigen::Index k = 0; k < depth; ++k, w += w_stride) {
    Packet wk[Packets];
#pragma GCC unroll 4
    for (int v = 0; v < Packets; ++v) wk[v] = ei::pload<Packet>(w + v * kLanes);
#pragma GCC unroll 8
    for (int r = 0; r < Rows; ++r) {
      const Packet xk = ei::pset1<Packet>(x[r * x_stride + k]);
#pragma GCC unroll 4
      for (int v = 0; v < Packets; ++v) acc[r][v] = ei::pmadd(xk, wk[v], acc[r][v]);
    }
  }
}

}  // namespace evb::kernels::detail
