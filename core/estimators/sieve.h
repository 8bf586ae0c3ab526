#pragma once

#include <memory>
#include <string>

#include "core/estimator.h"
#include "core/estimators/sieve_basis.h"
#include "core/kernels/triangular_row_norms.h"

namespace evb {

/// Options of the sieve estimator (reward_fit --estimator evb).
struct SieveOptions {
  SieveBasisKind basis = SieveBasisKind::kRff;  ///< --basis
  int features = 256;                           ///< --features (rff, relu)
  double lambda = 1e-6;                         ///< --lambda: ridge on the Gram matrix, 0 allowed
  double lengthscale = 0.0;                     ///< --lengthscale (rff; 0: median heuristic)
  double alpha = 0.05;                          ///< --alpha: the t quantile is t_{alpha/2, N-p}
};

/// EVB sieve / linear-basis explicit variance (paper 3.2.1, eq. 9; method.md estimator 1).
///
/// Omega(x) = t_{alpha/2, N-p} * sigma_hat * sqrt(xi(x)^T G^-1 xi(x)), G = sum_i xi_i xi_i^T +
/// lambda I, sigma_hat^2 = RSS / (N - p) of the least-squares fit to the synthetic responses
/// R_i = xi_i^T theta0 + eps_i (eq. 7). The paper-linear basis reproduces the paper's code:
/// raw rows, no intercept, Omega = 5 sigma_hat sqrt(x^T (X^T X)^-1 x), reward exp(-Omega^2).
///
/// Cached for scoring: A = c L^-1 (p x p, L the Cholesky factor of G, c the constant in front),
/// so a block costs one basis expansion, one GEMM (block x p times p x p) and row norms.
/// In float32 (--precision float32) the factor is computed in float64 as always and only the
/// block's expansion and product run in float32, on a float32 copy of (c L^-1)^T packed for the
/// row-stable kernels::TriangularRowNorms (half the multiply-adds of the dense product, no GEMM).
/// Threading: Score is const and safe for concurrent callers.
class Sieve : public SupportEstimator {
 public:
  explicit Sieve(SieveOptions options = {}) : options_(options) {}

  std::string kind() const override { return "evb"; }
  void Fit(const RowMatrix& rows, uint64_t seed) override;
  int dim() const override { return basis_.input_dim(); }
  void Save(ByteWriter& out) const override;
  void Load(ByteReader& in) override;
  Description Describe() const override;
  std::unique_ptr<SupportEstimator> CloneUnfitted() const override;
  bool standardize_input() const override { return options_.basis != SieveBasisKind::kPaperLinear; }
  double reward_power() const override { return options_.basis == SieveBasisKind::kPaperLinear ? 2.0 : 1.0; }
  double default_tau() const override { return options_.basis == SieveBasisKind::kPaperLinear ? 1.0 : 0.0; }
  bool supports_float32() const override { return true; }
  /// float32 by default: on the three bundled environments it leaves every basis's AUC unchanged
  /// to 4 decimals and the reward within 1e-5 (docs/estimators.md "Precision").
  Precision default_precision() const override { return Precision::kFloat32; }
  /// float32 scores a row by row-stable kernels (core/kernels/): no padding to a GEMM tile.
  Eigen::Index score_tile_rows() const override {
    return precision() == Precision::kFloat32 ? 1 : SupportEstimator::score_tile_rows();
  }

  const SieveOptions& options() const { return options_; }
  const SieveBasis& basis() const { return basis_; }
  /// sigma_hat of the synthetic-response regression and the constant c in front of the norm.
  double sigma_hat() const { return sigma_hat_; }
  double scale() const { return scale_; }
  /// The cached c L^-1.
  const Matrix& scaled_inverse_factor() const { return scaled_inverse_factor_; }

 protected:
  void ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const override;
  void PreparePrecision() override;

 private:
  void ScoreBlockFloat32(RowsRef rows, Eigen::Ref<Vector> omega) const;

  SieveOptions options_;
  SieveBasis basis_;
  int64_t rows_ = 0;
  double sigma_hat_ = 0.0;
  double t_quantile_ = 0.0;
  double scale_ = 0.0;
  double condition_ = 0.0;
  Matrix scaled_inverse_factor_;  // p x p lower triangular, c L^-1
  kernels::TriangularRowNorms factor_f_;  // float32 (c L^-1)^T, packed, for ScoreBlockFloat32
};

}  // namespace evb
