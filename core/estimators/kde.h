#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/base/serialize.h"
#include "core/base/types.h"
#include "core/kernels/gaussian_sums.h"

namespace evb {

/// Bandwidth rule of the kde estimator (--bandwidth).
enum class KdeBandwidth : int32_t {
  kFixed = 0,      ///< a number: the same h in every projected dimension
  kScott = 1,      ///< h_j = sigma_j N^(-1/(k+4))
  kSilverman = 2,  ///< h_j = sigma_j (4 / ((k+2) N))^(1/(k+4))
  kCv = 3,         ///< held-out log-likelihood (leave-one-out, or --cv-block folds) over the
                   ///< Kde::CvGrid() multipliers of Scott's h
};

/// Kernel-sum path of the kde estimator (--kde-method).
enum class KdeMethod : int32_t {
  kAuto = 0,    ///< kKdTree if few rows are in range (Kde::kKdTreeMaxWork), else kBrute
  kKdTree = 1,  ///< nanoflann radius search, kernel sum truncated at radius r (error <= tol)
  kBrute = 2,   ///< every term, no truncation: scoring by direct differences in vectorised loops
                ///< (a polynomial exp, relative error < 1e-14); fit-time sums with a fold left
                ///< out by a blocked GEMM for the squared distances
  kExact = 3,   ///< direct double loop without truncation (reference for tests)
};

/// Options of the kde estimator, parsed from --pca, --pca-variance, --whiten, --bandwidth,
/// --cv-block, --kde-method, --tol. The defaults (no projection, leave-one-out CV bandwidth,
/// tol 1e-100) are the measured best on the bundled expert data: AUC 0.99 / 0.97 / 0.97 on
/// Hopper / Walker2d / HalfCheetah for held-out expert pairs against action-shuffled pairs, where
/// the paper's route (PCA to 0.95 of the variance, whitened) reached 0.77 to 0.97 (docs/estimators.md).
struct KdeOptions {
  /// Kept principal components; 0 = no projection (all d dimensions as they are).
  int pca = 0;
  /// If > 0: keep the smallest k whose components explain this variance fraction (in (0, 1]).
  double pca_variance = 0.0;
  /// Divide each projected component by its standard deviation (Scott, Silverman and CV
  /// bandwidths scale with sigma_j, so whitening changes only a fixed bandwidth).
  bool whiten = false;
  /// Bandwidth rule, and h for KdeBandwidth::kFixed (in projected, possibly whitened units).
  KdeBandwidth bandwidth = KdeBandwidth::kCv;
  double fixed_bandwidth = 0.0;
  /// CV folds: consecutive blocks of this many rows (e.g. a trajectory length when rows arrive in
  /// time order); the likelihood of a row uses only the rows outside its block. 1 = leave-one-out.
  int cv_block = 1;
  /// Kernel-sum path used for scoring (and for the fit-time sums).
  KdeMethod method = KdeMethod::kAuto;
  /// Truncation tolerance and floor, in [1e-300, 0.1]: the KD-tree's absolute error bound on the
  /// (1/N) kernel sum, and the floor of that sum in Omega. Small, because a floor hit ties a row
  /// with every other floor hit (at 1e-8 the 23-d data saturated and the AUC fell to 0.5-0.8).
  double tol = 1e-100;

  /// Reads the options above from command-line options; throws InputError naming the option.
  static KdeOptions Parse(const EstimatorOptions& options);
  /// The bandwidth as written on the command line ("scott", "silverman", "cv" or the number).
  std::string BandwidthName() const;
};

/// Name of a kernel-sum path ("auto", "kdtree", "brute", "exact").
std::string KdeMethodName(KdeMethod method);

/// PCA + Gaussian kernel density support estimator (method.md section 4, paper 3.3).
///
/// z(x) = ((x - mean) V) / s: the k leading principal components V of the (standardised) expert
/// rows, s their standard deviations when whitening (else 1). With u = z / h (h_j the bandwidth
/// of component j) and the unnormalised kernel sum S(u) = (1/N) sum_i exp(-|u - u_i|^2 / 2),
///   f(z) = (2 pi)^(-k/2) (prod_j h_j)^(-1) S(u),
///   Omega(x) = max(0, log S_ref - log max(S(u(x)), tol)),
/// S_ref the largest S over the expert rows and tol the floor (so 0 <= Omega <= log(S_ref/tol)).
/// The KD-tree path neglects points with |u - u_i|^2 >= r^2 = 2 log(1/tol); each contributes at
/// most exp(-r^2/2) = tol to the (1/N) sum, so |S_kdtree - S| <= tol. The brute path has no
/// truncation (exponents are clamped at -700, a bias below 1e-304 << tol).
///
/// CV: for each multiplier m of Scott's h0 the mean held-out log density, each held-out density
/// floored at tol * (2 pi)^(-k/2) / prod h0_j (one floor for every m), from the same kernel sums
/// truncated so that their error stays below that floor.
///
/// Threading: Fit and Load are not thread-safe; every const method (Score, Density, Project, ...)
/// is safe for concurrent callers (nanoflann queries are const and use per-call result sets).
class Kde : public SupportEstimator {
 public:
  /// Smallest number of expert rows Fit accepts.
  static constexpr int kMinRows = 3;
  /// Auto path: the KD-tree when (share of the expert rows within the truncation radius of an
  /// expert row) * k^2 <= kKdTreeMaxWork, brute force otherwise. Measured (-march=native, AVX2;
  /// 4000 rows, 4096 queries, one thread): both cost the same at a share of about 0.15, 0.07,
  /// 0.04, 0.01, 0.003 for k = 3, 5, 8, 14, 23; the rule picked the faster path in all 25 cases.
  static constexpr double kKdTreeMaxWork = 2.0;
  /// Expert rows sampled (evenly spaced) to measure that share.
  static constexpr int kFractionSamples = 64;
  /// Components whose variance is below kMinVarianceRatio * (largest variance) are degenerate.
  static constexpr double kMinVarianceRatio = 1e-12;
  /// CV multipliers of Scott's h: 2^(t/4), t = -16..4 (1/16 to 2, 21 values, log-spaced).
  static constexpr int kCvGridMin = -16;
  /// Last exponent t of the CV grid.
  static constexpr int kCvGridMax = 4;
  /// Model payload version written by Save.
  static constexpr uint32_t kPayloadVersion = 1;

  /// An unfitted estimator with the given options (MakeKde parses them from the command line).
  explicit Kde(KdeOptions options = {});
  ~Kde() override;
  /// Not copyable (the KD-tree points into the scaled rows); CloneUnfitted copies the options.
  Kde(const Kde&) = delete;
  Kde& operator=(const Kde&) = delete;

  /// "kde".
  std::string kind() const override { return "kde"; }
  /// PCA, bandwidth (CV if asked), scaled rows, KD-tree and S_ref. Deterministic: seed unused.
  /// Throws InputError for fewer than kMinRows rows, non-finite values, --pca above d, a
  /// degenerate kept component or a --cv-block that leaves no rows out of the fold.
  void Fit(const RowMatrix& rows, uint64_t seed) override;
  /// Input dimension d (0 before Fit or Load).
  int dim() const override { return dim_; }
  /// Options, projection, bandwidths, CV scores, scaled rows and S_ref (never nanoflann's
  /// internals: Load rebuilds the tree, so scores after Load are bit-identical).
  void Save(ByteWriter& out) const override;
  /// Reads what Save wrote; FormatError on any inconsistent size, value or reference sum.
  void Load(ByteReader& in) override;
  /// Options, N, d, k, explained variance, h, CV multiplier, log f_ref, radius and error bound,
  /// Omega's cap, the resolved path and cache bytes.
  Description Describe() const override;
  /// A new unfitted Kde with the same options.
  std::unique_ptr<SupportEstimator> CloneUnfitted() const override;

  /// The CV grid of multipliers of Scott's h, in order.
  static std::vector<double> CvGrid();

  /// Projection z(x) (rows x k), in the units the bandwidth h is given in.
  RowMatrix Project(RowsRef rows) const;
  /// Density f(z(x)) of the projected rows (no floor; the resolved path, so within the error
  /// bound of the exact value).
  Vector Density(RowsRef rows) const;
  /// Density f(z) at already projected points (rows x k), e.g. a plotting grid.
  Vector DensityAtProjected(RowsRef z) const;
  /// Exact 1-D marginal density of component j at the values t (Fig. 10: the first PC).
  Vector MarginalDensity(int component, const Vector& t) const;
  /// Unnormalised kernel sums S(u(x)) of input rows by the given path (kAuto = the resolved one).
  Vector KernelSums(RowsRef rows, KdeMethod method) const;

  /// The options this estimator was made (or loaded) with.
  const KdeOptions& options() const { return options_; }
  /// Number of expert rows N.
  int rows() const { return static_cast<int>(scaled_.rows()); }
  /// Number of kept components k (d without projection).
  int components() const { return static_cast<int>(scaled_.cols()); }
  /// Centre of the projection (d; the expert mean, 0 without projection).
  const Vector& center() const { return center_; }
  /// Orthonormal components V (d x k; the identity without projection).
  const Matrix& basis() const { return basis_; }
  /// Whitening scales s (k; sqrt of the component variances, or 1 without --whiten).
  const Vector& whiten_scale() const { return whiten_scale_; }
  /// Sample variances of all d principal components (or of the d columns without projection),
  /// sorted descending for PCA.
  const Vector& component_variance() const { return component_variance_; }
  /// Fraction of the total variance explained by the k kept components.
  double explained_variance() const;
  /// Bandwidth h_j per projected dimension (k).
  const Vector& bandwidths() const { return bandwidth_; }
  /// Sample std of each projected dimension (k), the sigma of Scott's and Silverman's rules.
  const Vector& projected_std() const { return projected_std_; }
  /// CV: the chosen multiplier of Scott's h (1 otherwise).
  double cv_multiplier() const { return cv_multiplier_; }
  /// CV: mean held-out log density per CvGrid() multiplier (empty unless --bandwidth cv).
  const std::vector<double>& cv_scores() const { return cv_scores_; }
  /// Reference kernel sum S_ref (the largest over the expert rows).
  double ref_sum() const { return ref_sum_; }
  /// The expert row attaining S_ref.
  int ref_row() const { return ref_row_; }
  /// log f_ref = log S_ref + log of the normalising constant.
  double log_f_ref() const;
  /// log of the normalising constant (2 pi)^(-k/2) / prod_j h_j.
  double log_norm() const { return log_norm_; }
  /// Truncation radius r in units of h (r^2 = 2 log(1/tol)).
  double radius() const;
  /// Bound on |S_path - S_exact| for the resolved path (tol for the KD-tree, 0 otherwise: only
  /// rounding); the floor is tol for every path.
  double error_bound() const;
  /// Largest possible Omega, log(S_ref / tol).
  double omega_max() const;
  /// The resolved kernel-sum path (never kAuto once fitted).
  KdeMethod method_used() const { return method_used_; }
  /// Measured share of the expert rows within the truncation radius of an expert row.
  double neighbour_fraction() const { return neighbour_fraction_; }
  /// Bytes held for scoring: scaled rows, their norms, the projection and the KD-tree.
  int64_t cache_bytes() const;

  /// float32 scoring (docs/estimators.md "Precision") runs on the brute-force path only: with
  /// --kde-method brute or auto (a float32 fit resolves auto to brute force; a float64 model
  /// whose auto path resolved to the KD-tree refuses a later set_precision(float32)).
  bool supports_float32() const override {
    return options_.method == KdeMethod::kBrute || options_.method == KdeMethod::kAuto;
  }
  /// float32 where there is a float32 kernel (measured on the three environments to keep the
  /// separation and the reward: docs/estimators.md "Precision"), float64 on the KD-tree and
  /// exact paths.
  Precision default_precision() const override {
    return supports_float32() ? Precision::kFloat32 : Precision::kFloat64;
  }

  /// Rows per parallel scoring block.
  Eigen::Index block_rows() const override { return kScoreBlockRows; }
  /// 1: every scoring path sums each query row on its own (no GEMM), so no padding is needed for
  /// a row's score to be the same whatever rows share its batch.
  Eigen::Index score_tile_rows() const override { return 1; }

  /// One kernel-sum pass: kernel exp(-0.5 * inv_m2 * |u - u_i|^2), truncation radius2 (KD-tree
  /// path), the path, and for cross-validation the folds: with fold > 0, query q is expert row
  /// offset + q and skips the rows of its own fold of `fold` consecutive rows.
  struct Pass {
    double inv_m2 = 1.0;                   ///< 1 / m^2 for bandwidth m h
    double radius2 = 0.0;                  ///< squared truncation radius, in the rows' units
    KdeMethod method = KdeMethod::kExact;  ///< resolved path (never kAuto)
    Eigen::Index fold = 0;                 ///< CV fold length (0: no fold left out)
    Eigen::Index offset = 0;               ///< expert row index of the first query
    const Matrix* ref_cols = nullptr;      ///< the reference rows column-major (null: copied per call)
  };

 protected:
  void ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const override;
  /// float32: the column-major reference rows in float; refuses a model whose path is not brute.
  void PreparePrecision() override;

 private:
  struct Tree;

  // kernel sums of scaled queries against scaled_ref (parallel over fixed blocks at the rows:
  // deterministic)
  static void SumsFor(const RowMatrix& scaled_ref, const Vector& ref_norms, const Tree* tree, RowsRef queries,
                      const Pass& pass, Eigen::Ref<Vector> sums);
  static Vector SumsAtRows(const RowMatrix& scaled_ref, const Vector& ref_norms, const Tree* tree,
                           const Pass& pass);
  static double NeighbourFraction(const RowMatrix& scaled_ref, const Tree& tree, double radius2);
  static std::unique_ptr<Tree> BuildTree(const RowMatrix& scaled);
  // auto: the KD-tree when the in-radius share times k^2 is small enough, else brute force
  static KdeMethod Resolve(KdeMethod method, double neighbour_fraction, Eigen::Index k);
  RowMatrix ScaledProject(RowsRef rows) const;
  // a pass over the fitted rows with the given path (kAuto = the resolved one)
  Pass ScoringPass(KdeMethod method) const;
  // rebuilds projection, norms and tree from the stored parameters (Fit and Load)
  void BuildCaches();
  void Reset();

  KdeOptions options_;
  int dim_ = 0;
  Vector center_;
  Matrix basis_;
  Vector whiten_scale_;
  Vector component_variance_;
  Vector projected_std_;
  Vector bandwidth_;
  double cv_multiplier_ = 1.0;
  std::vector<double> cv_scores_;
  RowMatrix scaled_;
  Matrix scaled_cols_;  // the same, column-major: the brute path's layout
  Eigen::MatrixXf scaled_cols_f32_;  // the same in float, when scoring in float32 (else empty)
  kernels::GaussianSums sums_f32_;   // float32 scoring's kernel sums over scaled_ (else empty)
  double ref_sum_ = 0.0;
  int ref_row_ = -1;
  KdeMethod method_used_ = KdeMethod::kAuto;
  double neighbour_fraction_ = 0.0;
  // caches rebuilt from the above
  Matrix projection_;  // d x k: basis / (whiten scale * h)
  Vector shift_;       // k: center projected and scaled
  Vector norms_;       // N: |u_i|^2
  double log_norm_ = 0.0;
  std::unique_ptr<Tree> tree_;
};

}  // namespace evb
