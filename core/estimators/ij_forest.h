#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/estimators/regression_tree.h"

namespace evb {

/// Which variance Omega is the square root of.
enum class IjVariance : int32_t {
  /// V_IJ-U, the Monte Carlo bias-corrected estimate (method.md; the default).
  kCorrected = 0,
  /// V_IJ of eq. 11 as the paper writes it, without the correction.
  kRaw = 1,
};

/// Options of the infinitesimal-jackknife forest (command line: --trees, --min-leaf,
/// --max-features, --max-depth, --signal, --variance iju|ij).
struct IjForestOptions {
  /// B, the number of bootstrap trees (>= 2).
  int trees = 200;
  /// Smallest leaf, in bootstrap draws (duplicates counted).
  int min_leaf = 5;
  /// Fraction of the d features tried per split, in (0, 1]; round(fraction * d), at least 1.
  /// 0.15 (2 of Hopper's 14): few features per split decorrelate the trees, and their
  /// disagreement is what sees joint support (Hopper AUC 0.95 for V_IJ at 0.15, 0.93 at 1/3,
  /// 0.78 at 1).
  double max_features = 0.15;
  /// Deepest tree level (root = 0); 0 = unlimited.
  int max_depth = 0;
  /// Standard deviation of the random smooth part of the synthetic response (noise sd is 1);
  /// 3 because trees that disagree on a smooth function extrapolate differently off support
  /// (Hopper AUC for V_IJ: 0.82 at 0, 0.89 at 1, 0.95 at 3).
  double signal = 3.0;
  /// --variance ij (raw V_IJ, the paper's eq. 11; default) or iju (bias-corrected V_IJ-U, as
  /// method.md states it). The default is ij because V_IJ-U does not separate joint
  /// state-action support on the bundled data (AUC about 0.5; docs/estimators.md).
  IjVariance variance = IjVariance::kRaw;
};

/// Support score from the infinitesimal-jackknife variance of a random forest (paper 3.2.2,
/// eqs. 10-11; Wager, Hastie & Efron 2014).
///
/// Fit draws B bootstrap samples of the N standardised rows (in-bag counts N_bi) and grows one
/// CART tree per sample on synthetic responses
///   R_i = sum_{k<8} a_k cos(w_k . x_i + c_k) + eps_i,
///   w_k ~ N(0, I/d), c_k ~ U[0, 2 pi), a_k ~ N(0, 2 signal^2 / 8), eps_i ~ N(0, 1),
/// all seeded (the forest's variance, not its fit, is what is wanted). With T_b(x) the tree
/// predictions and tbar(x) their mean,
///   V_IJ(x)   = sum_i ( (1/B) sum_b (N_bi - 1) (T_b(x) - tbar(x)) )^2           (eq. 11)
///   V_IJ-U(x) = V_IJ(x) - (N / B^2) sum_b (T_b(x) - tbar(x))^2                   (bias-corrected)
///   Omega(x)  = sqrt(max(V_IJ-U(x), kVarianceFloor))    (--variance iju)
///   Omega(x)  = sqrt(max(V_IJ(x), kVarianceFloor))      (--variance ij, the default).
/// Negative V_IJ-U (Monte Carlo noise of a finite B) is floored and the fraction of training
/// rows floored at fit time is reported by Describe. With B << N the raw V_IJ is dominated by
/// its Monte Carlo term (N/B) var_b T_b(x), the trees' disagreement, which is what separates
/// joint state-action support on the bundled Hopper data; V_IJ-U removes exactly that term
/// (see docs/estimators.md).
///
/// Cached for scoring: the flat tree arrays, the centred N x B count matrix C = (N_bi - 1) and
/// its B x B Gram C^T C. Since V_IJ = p^T C^T C p / B^2 (p the centred tree predictions), a
/// block of m rows costs m B tree walks and one (m x B) x (B x B) GEMM: O(m B^2) flops instead
/// of the O(m B N) of the N x B product, and m B doubles of scratch.
///
/// Threading: Fit and Load are not thread-safe; Score, ScoreBlock and every const method are.
class IjForest : public SupportEstimator {
 public:
  /// Kind name on the command line and in model files.
  static constexpr const char* kKind = "ij";
  /// Floor of V_IJ-U before the square root (responses have unit noise, so this is absolute).
  static constexpr double kVarianceFloor = 1e-12;
  /// Number of random cosines in the synthetic response.
  static constexpr int kCosineTerms = 8;
  /// Rows per scoring block.
  static constexpr Eigen::Index kBlockRows = kScoreBlockRows;

  /// Throws InputError naming the option when an option is out of range.
  explicit IjForest(const IjForestOptions& options = {});

  /// Per-row variances of a batch, split by stage of eq. 11 (for diagnostics and tests).
  struct Variances {
    /// V_IJ(x), the raw infinitesimal-jackknife variance.
    Vector v_ij;
    /// (N / B^2) sum_b (T_b(x) - tbar(x))^2, the Monte Carlo bias subtracted from V_IJ.
    Vector correction;
  };

  std::string kind() const override { return kKind; }
  /// Throws InputError if rows are not finite or N < 2 * min_leaf.
  void Fit(const RowMatrix& rows, uint64_t seed) override;
  int dim() const override { return dim_; }
  void Save(ByteWriter& out) const override;
  /// Throws FormatError on any size, index or count inconsistency (nothing is changed then).
  void Load(ByteReader& in) override;
  Description Describe() const override;
  std::unique_ptr<SupportEstimator> CloneUnfitted() const override;
  Eigen::Index block_rows() const override;

  /// V_IJ and its correction for a batch (same kernel as ScoreBlock, serial).
  Variances ComputeVariances(RowsRef rows) const;
  /// The variance Omega^2 is taken from before the floor: V_IJ - correction (--variance iju) or
  /// V_IJ (--variance ij).
  Vector ScoredVariance(const Variances& v) const;
  /// Tree predictions T_b(x), rows x B.
  Matrix TreePredictions(RowsRef rows) const;
  /// In-bag counts N_bi, N x B (recovered exactly from the cached centred matrix).
  Eigen::MatrixXi InBagCounts() const;

  /// The options this forest was made with.
  const IjForestOptions& options() const { return options_; }
  /// Number of training rows N (0 before Fit or Load).
  int64_t rows() const { return centred_counts_.rows(); }
  /// Number of trees B once fitted.
  int trees() const { return static_cast<int>(trees_.size()); }
  /// Tree b (0 <= b < trees()).
  const RegressionTree& tree(int b) const { return trees_.at(b); }
  /// The cached centred count matrix N_bi - 1, N x B.
  const Matrix& centred_counts() const { return centred_counts_; }
  /// The synthetic training responses R_i the trees were grown on.
  const Vector& responses() const { return responses_; }
  /// Fraction of training rows whose scored variance (V_IJ-U or V_IJ) was floored at fit time.
  double floor_fraction() const { return floor_fraction_; }
  /// Bytes of the scoring cache (tree arrays and the count matrix).
  int64_t cache_bytes() const;

 protected:
  void ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const override;

 private:
  TreeParams MakeTreeParams(int d) const;
  // eq. 11 on one block: fills v_ij and correction (rows.rows() entries each)
  void BlockVariances(RowsRef rows, Eigen::Ref<Vector> v_ij, Eigen::Ref<Vector> correction) const;
  static Matrix CountGram(const Matrix& centred_counts);

  IjForestOptions options_;
  uint64_t seed_ = 0;
  int dim_ = 0;
  std::vector<RegressionTree> trees_;
  Matrix centred_counts_;
  Matrix count_gram_;  // C^T C, derived from centred_counts_ at fit and load (not stored)
  Vector responses_;
  double floor_fraction_ = 0.0;
  double train_omega_median_ = 0.0;
};

}  // namespace evb
