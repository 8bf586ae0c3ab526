#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/base/serialize.h"
#include "core/base/types.h"
#include "core/kernels/triangular_row_norms.h"

namespace evb {

/// The analytic neural tangent kernel Theta of a fully connected ReLU network with `depth`
/// hidden layers and a linear scalar readout, in the NTK parametrisation (Jacot et al. 2018):
///
///   h^1 = W^0 x / sqrt(d) + beta b^0,  h^{l+1} = W^l phi(h^l) / sqrt(n) + beta b^l,
///   f = W^D phi(h^D) / sqrt(n) + beta b^D,  phi(z) = sqrt(2) max(z, 0)  (c = 2, He scaling),
///
/// all weights and biases N(0, 1), width n -> infinity. The kernel is the arc-cosine recursion
///
///   Sigma^0(x, y)  = x.y / d + beta^2
///   n_h(x, y)      = sqrt(Sigma^{h-1}(x, x) Sigma^{h-1}(y, y))
///   cos t_h        = Sigma^{h-1}(x, y) / n_h(x, y), clamped to [-1, 1]
///   Sigma^h(x, y)  = (1/pi) n_h(x, y) (sin t_h + (pi - t_h) cos t_h) + beta^2
///   dSigma^h(x, y) = (pi - t_h) / pi
///   Theta^0 = Sigma^0,  Theta^h = Theta^{h-1} dSigma^h + Sigma^h,  Theta = Theta^D.
///
/// With c = 2 the diagonal is closed form: Sigma^h(x, x) = q(x) + h beta^2 with
/// q(x) = |x|^2 / d + beta^2, hence Theta(x, x) = (D + 1) q(x) + beta^2 D (D + 1) / 2.
///
/// Threading: immutable after construction; every method is const and thread-safe.
class NtkKernel {
 public:
  /// depth >= 1 hidden layers, bias beta >= 0 (the standard deviation of every bias).
  NtkKernel(int depth, double bias);

  /// Theta(a_i, b_j) for every pair (a.rows() x b.rows()): one GEMM for Sigma^0, then the
  /// elementwise recursion. a and b must have the same number of columns.
  Matrix Cross(RowsRef a, RowsRef b) const;
  /// Theta(x_i, x_i) for every row, from the closed form above.
  Vector Diagonal(RowsRef rows) const;
  /// The symmetric Gram matrix Theta(X, X): the strict lower triangle by recursion (one SYRK for
  /// Sigma^0), the diagonal from the closed form, the upper triangle mirrored.
  Matrix Gram(RowsRef rows) const;

  /// Number of hidden ReLU layers D.
  int depth() const { return depth_; }
  /// Bias standard deviation beta.
  double bias() const { return bias_; }

 private:
  int depth_;
  double bias_;
};

/// Options of the ntk estimator (command line: --depth, --lambda, --inducing, --bias).
struct NtkOptions {
  /// Hidden ReLU layers D of the kernel (--depth). 1 gave the best held-out separation on the
  /// bundled Hopper, Walker2d and HalfCheetah data (docs/estimators.md); 2 and 3 are within
  /// 0.003 AUC at --bias 2.
  int depth = 1;
  /// Ridge relative to the mean Gram diagonal: the absolute ridge is
  /// lambda * mean_i Theta(x_i, x_i) (--lambda). 0 is allowed (noise-free posterior) but the
  /// fit fails on a singular Gram matrix.
  double lambda = 1e-3;
  /// Inducing points M (--inducing): 0 = automatic (exact for N <= Ntk::kExactMaxRows = 6000,
  /// else Ntk::kAutoInducing = 1000 points); M >= 1 = Nystrom with at most M points (M <= N;
  /// M = N reproduces exact up to the jitter).
  int64_t inducing = 0;
  /// Bias standard deviation beta of the network (--bias).
  double bias = 2.0;
};

/// Neural-tangent-kernel posterior variance (method.md section 3, paper 3.2.3):
///
///   v(x) = Theta(x, x) - Theta(x, X) (Theta(X, X) + r I)^-1 Theta(X, x),
///   Omega(x) = sqrt(max(v, 0)),
///
/// r = lambda * mean_i Theta(x_i, x_i). Exact mode caches X and the Cholesky factor L of
/// Theta(X, X) + r I; a batch is one kernel evaluation Theta(X, B), one triangular solve
/// L^-1 Theta(X, B) and column norms: O(N d + N^2) per row, O(N^2 d + N^3 / 3) to fit.
///
/// Nystrom mode caches M inducing rows Z, chosen from X by greedy pivoted Cholesky on Theta
/// (each pivot is the row whose residual variance Theta(x, x) - Q(x, x) is largest; deterministic,
/// ties to the lowest row; above kMaxCandidates rows the candidates are a seeded uniform subset),
/// the factor L_Z of Theta(Z, Z) + eps I (eps a small jitter) and the factor L_A of
/// A = Phi^T Phi + r I, Phi = Theta(X, Z) L_Z^-T. With phi = L_Z^-1 Theta(Z, x),
///
///   v(x) = Theta(x, x) - |phi|^2 + r |L_A^-1 phi|^2,
///
/// the DTC predictive variance: r phi^T A^-1 phi is the exact posterior variance under the
/// Nystrom kernel Q(x, y) = phi(x).phi(y) (Woodbury), plus the Nystrom residual
/// Theta(x, x) - Q(x, x) >= 0. O(M d + M^2) per row, O(N M^2 + M^3) to fit (selection included).
/// Selection stops early, with fewer than M points, once every candidate's residual is below
/// 1e-10 of the mean Gram diagonal.
///
/// Threading: Fit and Load are not thread-safe; Score is const and safe for concurrent callers.
class Ntk : public SupportEstimator {
 public:
  /// Exact mode is used up to this many rows when --inducing is 0.
  static constexpr int64_t kExactMaxRows = 6000;
  /// Inducing points used above kExactMaxRows when --inducing is 0.
  static constexpr int64_t kAutoInducing = 1000;
  /// Most candidate rows the pivoted selection scans (memory candidates x M doubles).
  static constexpr int64_t kMaxCandidates = 10000;
  /// Largest accepted --depth.
  static constexpr int kMaxDepth = 32;
  /// Largest accepted --bias.
  static constexpr double kMaxBias = 100.0;
  /// Largest accepted --lambda.
  static constexpr double kMaxLambda = 1e6;
  /// Largest accepted --inducing.
  static constexpr int64_t kMaxInducing = 100000;

  /// Scoring mode of a fitted model.
  enum class Mode : uint8_t { kUnfitted = 0, kExact = 1, kNystrom = 2 };

  /// Throws InputError naming the option when a value is out of range.
  explicit Ntk(const NtkOptions& options = NtkOptions{});

  std::string kind() const override { return "ntk"; }
  /// float32 scoring: the prior variance and the cross kernel stay float64; the quadratic forms
  /// are norms of products with the triangular inverses, computed in float64 at fit time and
  /// rounded once (kernels::TriangularRowNorms), so v's error is relative to Theta(x, x).
  bool supports_float32() const override { return true; }
  /// float32 by default: on the three bundled environments it leaves the AUC unchanged to 4
  /// decimals and the reward within 1e-4 (docs/estimators.md "Precision").
  Precision default_precision() const override { return Precision::kFloat32; }
  /// Throws InputError for fewer than 2 rows, non-finite values, M > N or a Gram factorisation
  /// that fails (the message suggests a larger --lambda).
  void Fit(const RowMatrix& rows, uint64_t seed) override;
  int dim() const override { return dim_; }
  void Save(ByteWriter& out) const override;
  /// Throws FormatError for a bad version, out-of-range options or inconsistent sizes; leaves
  /// the estimator unchanged on failure.
  void Load(ByteReader& in) override;
  Description Describe() const override;
  std::unique_ptr<SupportEstimator> CloneUnfitted() const override;

  /// The options this estimator was made with.
  const NtkOptions& options() const { return options_; }
  /// The kernel (depth and bias from the options).
  const NtkKernel& kernel() const { return kernel_; }
  /// Scoring mode (kUnfitted before Fit or Load).
  Mode mode() const { return mode_; }
  /// Absolute ridge r = lambda * mean Gram diagonal (0 before fitting).
  double ridge() const { return ridge_; }
  /// Jitter eps added to Theta(Z, Z) in Nystrom mode (0 in exact mode).
  double jitter() const { return jitter_; }
  /// Training rows N.
  int64_t rows() const { return rows_; }
  /// Largest residual Theta(x, x) - Q(x, x) over the selection's candidate rows (Nystrom mode).
  double residual_max() const { return residual_max_; }
  /// Inducing points M in Nystrom mode (at most --inducing), 0 in exact mode.
  int64_t inducing_points() const { return mode_ == Mode::kNystrom ? points_.rows() : 0; }
  /// The cached rows: X in exact mode, Z in Nystrom mode.
  const RowMatrix& points() const { return points_; }

 protected:
  void ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const override;
  void PreparePrecision() override;

 private:
  void ScoreBlockFloat32(RowsRef rows, Eigen::Ref<Vector> omega) const;
  // takes other's state but keeps this estimator's scoring precision (and prepares its caches)
  void Replace(Ntk&& other);
  void FitExact(const RowMatrix& rows);
  void FitNystrom(const RowMatrix& rows, int64_t m_requested, uint64_t seed);
  // indices of at most m inducing rows of X, ascending
  std::vector<Eigen::Index> SelectInducing(const RowMatrix& rows, int64_t m, uint64_t seed,
                                           double mean_diag, double* residual_max) const;

  NtkOptions options_;
  NtkKernel kernel_;
  Mode mode_ = Mode::kUnfitted;
  int dim_ = 0;
  int64_t rows_ = 0;
  uint64_t seed_ = 0;
  double mean_diag_ = 0.0;
  double ridge_ = 0.0;
  double jitter_ = 0.0;
  double residual_max_ = 0.0;
  // cheap lower bounds on the condition numbers, (max_i L_ii / min_i L_ii)^2
  double cond_gram_ = 0.0;
  double cond_a_ = 0.0;
  RowMatrix points_;
  // exact: L of Theta(X, X) + r I; nystrom: L_Z of Theta(Z, Z) + eps I (lower, upper zero)
  Matrix factor_;
  // nystrom only: L_A of Phi^T Phi + r I
  Matrix factor_a_;
  // float32 only: (L^-1)^T (exact) or (L_Z^-1)^T, and (sqrt(r) L_A^-1 L_Z^-1)^T (nystrom), packed
  kernels::TriangularRowNorms residual_f_;
  kernels::TriangularRowNorms posterior_f_;
};

}  // namespace evb
