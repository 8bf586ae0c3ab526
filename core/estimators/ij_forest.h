#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/estimators/regression_tree.h"

namespace evb {

/// Options of the infinitesimal-jackknife forest (command line: --trees, --min-leaf,
/// --max-features, --max-depth, --signal).
struct IjForestOptions {
  /// B, the number of bootstrap trees (>= 2).
  int trees = 200;
  /// Smallest leaf, in bootstrap draws (duplicates counted).
  int min_leaf = 5;
  /// Fraction of the d features tried per split, in (0, 1]; round(fraction * d), at least 1.
  double max_features = 1.0 / 3.0;
  /// Deepest tree level (root = 0); 0 = unlimited.
  int max_depth = 0;
  /// Standard deviation of the random smooth part of the synthetic response (noise sd is 1).
  double signal = 1.0;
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
///   Omega(x)  = sqrt(max(V_IJ-U(x), kVarianceFloor)).
/// Negative V_IJ-U (Monte Carlo noise of a finite B) is floored and the fraction of training
/// rows floored at fit time is reported by Describe.
///
/// Cached for scoring: the flat tree arrays and the centred N x B count matrix (N_bi - 1). A
/// block of m rows costs m B tree walks, one (m x B) x (B x N) GEMM and row norms: O(m B N)
/// flops and m N doubles of scratch per block (block_rows keeps that near 8 MB).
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
  /// Target scratch per scoring block, in doubles (block_rows * N).
  static constexpr int64_t kBlockScratchDoubles = int64_t{1} << 20;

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
  /// Fraction of training rows whose V_IJ-U was floored at fit time.
  double floor_fraction() const { return floor_fraction_; }
  /// Bytes of the scoring cache (tree arrays and the count matrix).
  int64_t cache_bytes() const;

 protected:
  void ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const override;

 private:
  TreeParams MakeTreeParams(int d) const;
  // eq. 11 on one block: fills v_ij and correction (rows.rows() entries each)
  void BlockVariances(RowsRef rows, Eigen::Ref<Vector> v_ij, Eigen::Ref<Vector> correction) const;

  IjForestOptions options_;
  uint64_t seed_ = 0;
  int dim_ = 0;
  std::vector<RegressionTree> trees_;
  Matrix centred_counts_;
  Vector responses_;
  double floor_fraction_ = 0.0;
  double train_omega_median_ = 0.0;
};

}  // namespace evb
