#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "core/base/types.h"

namespace evb::kernels {

/// S(u) = sum_i exp(-|u - r_i|^2 / 2) over a fixed set of reference rows r_i, in float32, for
/// many query rows u: the KDE's brute-force kernel sum (core/estimators/kde.h), in bandwidth
/// units.
///
/// The reference rows are packed once, scaled by sqrt(log2(e) / 2) so that each term is 2^E with
/// E = -|u' - r'_i|^2 in the scaled units, in panels of 16 rows with one 16-float vector per
/// coordinate (the last panel padded with rows far from any query, whose terms are exactly 0 on
/// the AVX-512 path and below 1.2e-38 each on the portable one). A call takes the queries four at
/// a time against each panel: per 16 terms, K subtractions and fused multiply-adds for E (the
/// difference form, accurate to its own size, not ||u||^2 + ||r||^2 - 2 u.r, which loses the
/// leading digits of a small distance), then 2^E as 2^n 2^f with n = round(E), a degree-5
/// polynomial for 2^f on [-1/2, 1/2] (`Exp2Reduced`, core/kernels/exp2_reduced.h) and, with AVX-512,
/// vrndscaleps / vscalefps for the rounding and the scaling (exact underflow to 0 for very
/// negative E); without it, the shifter trick with E clamped at -126. Each query's terms go into
/// its own 16 float lanes, added into 16 double lanes every 32 panels (512 rows), which are summed
/// in lane order at the end.
///
/// Row-stable: a query's sum is the same instructions in the same order wherever it sits in the
/// call (a short last group runs the same instructions for fewer queries), so it is
/// bit-identical alone and in any batch. Relative error of each term: under 3e-7 from the
/// polynomial, plus about |E| x 1e-7 from the float roundings of E (larger for the far terms,
/// which weigh little); on whole sums within 1.2e-6 of a float64 direct sum in
/// tests/core/kernels/gaussian_sums_test.cc (its bound: 2e-6).
///
/// Threading: const methods are safe for concurrent callers.
class GaussianSums {
 public:
  GaussianSums() = default;
  /// Packs the rows of ref (N x K, in bandwidth units).
  explicit GaussianSums(const Eigen::Ref<const RowMatrix>& ref);

  Eigen::Index rows() const { return n_; }
  Eigen::Index cols() const { return k_; }
  bool empty() const { return n_ == 0; }
  size_t bytes() const { return data_.size() * sizeof(float); }

  /// out[q] = S(u_q) for the b rows of u (row-major, K columns, in bandwidth units; rounded to
  /// float32 after the scaling).
  void Apply(const Eigen::Ref<const RowMatrix>& u, double* out) const;

  /// The same by the portable exponential (the path of CPUs without AVX-512), for its test.
  void ApplyPortable(const Eigen::Ref<const RowMatrix>& u, double* out) const;

 private:
  template <bool kAvx512>
  void ApplyWith(const Eigen::Ref<const RowMatrix>& u, double* out) const;

  Eigen::Index n_ = 0;
  Eigen::Index k_ = 0;
  Eigen::Index panels_ = 0;
  std::vector<float, Eigen::aligned_allocator<float>> data_;  // panel p, coordinate k: 16 floats
};

}  // namespace evb::kernels
