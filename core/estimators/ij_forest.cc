#include "core/estimators/ij_forest.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <utility>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/base/check.h"
#include "core/base/random.h"
#include "core/parallel_blocks.h"
#include "core/metrics.h"
#include "core/registry.h"

namespace evb {

namespace {

constexpr uint32_t kFormatVersion = 1;
constexpr const char* kVarianceNames[] = {"iju", "ij"};
constexpr int kMaxTrees = 100000;
constexpr int kMaxMinLeaf = 1000000;
constexpr int kMaxDepth = 1000;
constexpr double kMaxSignal = 1000.0;
constexpr int64_t kMaxRows = std::numeric_limits<int32_t>::max() / 2;

// eq. 7 spirit: R = sum_k a_k cos(w_k . x + c_k) + eps, drawn from the master stream
Vector SyntheticResponses(const RowMatrix& rows, double signal, std::mt19937_64& rng) {
  const Eigen::Index n = rows.rows(), d = rows.cols();
  const int k_terms = IjForest::kCosineTerms;
  Matrix w(d, k_terms);
  Vector c(k_terms), a(k_terms);
  const double w_scale = 1.0 / std::sqrt(static_cast<double>(d));
  const double a_scale = signal * std::sqrt(2.0 / k_terms);
  for (int k = 0; k < k_terms; ++k) {
    for (Eigen::Index j = 0; j < d; ++j) w(j, k) = w_scale * StandardNormal(rng);
    c[k] = Uniform(rng, 0.0, 2.0 * std::numbers::pi);
    a[k] = a_scale * StandardNormal(rng);
  }
  // smooth part: cosines of random projections (var signal^2 for unit-variance projections)
  const Matrix phase = (rows * w).rowwise() + c.transpose();
  Vector y = phase.array().cos().matrix() * a;
  // unit noise
  for (Eigen::Index i = 0; i < n; ++i) y[i] += StandardNormal(rng);
  return y;
}

// option ranges, shared by the constructor and Load
void CheckOptions(const IjForestOptions& o) {
  EVB_THROW_UNLESS(o.trees >= 2 && o.trees <= kMaxTrees,
                   "--trees " << o.trees << " is out of range [2, " << kMaxTrees
                              << "]: the jackknife needs at least two trees");
  EVB_THROW_UNLESS(o.min_leaf >= 1 && o.min_leaf <= kMaxMinLeaf,
                   "--min-leaf " << o.min_leaf << " is out of range [1, " << kMaxMinLeaf << "]");
  EVB_THROW_UNLESS(o.max_features > 0.0 && o.max_features <= 1.0,
                   "--max-features " << o.max_features
                                     << " must be a fraction of the features in (0, 1]");
  EVB_THROW_UNLESS(o.max_depth >= 0 && o.max_depth <= kMaxDepth,
                   "--max-depth " << o.max_depth << " is out of range [0, " << kMaxDepth
                                  << "] (0 = unlimited)");
  EVB_THROW_UNLESS(o.signal >= 0.0 && o.signal <= kMaxSignal,
                   "--signal " << o.signal << " is out of range [0, " << kMaxSignal << "]");
  EVB_THROW_UNLESS(o.variance == IjVariance::kCorrected || o.variance == IjVariance::kRaw,
                   "--variance must be iju or ij");
}

}  // namespace

IjForest::IjForest(const IjForestOptions& options) : options_(options) { CheckOptions(options_); }

TreeParams IjForest::MakeTreeParams(int d) const {
  TreeParams p;
  p.min_leaf = options_.min_leaf;
  p.max_depth = options_.max_depth;
  p.features_per_split =
      std::clamp(static_cast<int>(std::lround(options_.max_features * d)), 1, d);
  return p;
}

void IjForest::Fit(const RowMatrix& rows, uint64_t seed) {
  const Eigen::Index n = rows.rows();
  const Eigen::Index d = rows.cols();
  EVB_THROW_UNLESS(d >= 1, "the ij forest needs rows with at least one column");
  EVB_THROW_UNLESS(n >= 2 * static_cast<Eigen::Index>(options_.min_leaf),
                   "the ij forest needs at least 2 * --min-leaf = " << 2 * options_.min_leaf
                       << " rows for a tree to split, got " << n
                       << "; give more rows or lower --min-leaf");
  EVB_THROW_UNLESS(n <= kMaxRows, "the ij forest takes at most " << kMaxRows << " rows, got " << n);
  EVB_THROW_UNLESS(rows.allFinite(), "the ij forest needs finite rows (NaN or inf in the input)");

  const int b_trees = options_.trees;
  const TreeParams params = MakeTreeParams(static_cast<int>(d));

  // master stream: synthetic responses first, then one seed per tree (scheduling-independent)
  std::mt19937_64 master(seed);
  Vector y = SyntheticResponses(rows, options_.signal, master);
  std::vector<uint64_t> tree_seeds(b_trees);
  for (auto& s : tree_seeds) s = master();

  // per tree: bootstrap counts N_bi (N draws with replacement), then the tree on those weights
  std::vector<RegressionTree> trees(b_trees);
  Matrix centred(n, b_trees);
  tbb::parallel_for(tbb::blocked_range<int>(0, b_trees, 1), [&](const tbb::blocked_range<int>& r) {
    std::vector<int32_t> counts(n);
    for (int b = r.begin(); b != r.end(); ++b) {
      std::mt19937_64 rng(tree_seeds[b]);
      std::fill(counts.begin(), counts.end(), 0);
      for (Eigen::Index draw = 0; draw < n; ++draw) ++counts[UniformBelow(rng, n)];
      trees[b].Fit(rows, y, counts, params, rng);
      for (Eigen::Index i = 0; i < n; ++i) centred(i, b) = counts[i] - 1.0;
    }
  });

  seed_ = seed;
  dim_ = static_cast<int>(d);
  trees_ = std::move(trees);
  centred_counts_ = std::move(centred);
  count_gram_ = CountGram(centred_counts_);
  responses_ = std::move(y);

  // fit diagnostics: the scored variance on the training rows, fraction floored, median Omega
  const Vector omega2 = ScoredVariance(ComputeVariances(rows));
  floor_fraction_ = static_cast<double>((omega2.array() < kVarianceFloor).count()) / n;
  train_omega_median_ = Quantile(omega2.cwiseMax(kVarianceFloor).cwiseSqrt(), 0.5);
}

Matrix IjForest::CountGram(const Matrix& centred_counts) {
  // Q = C^T C (B x B), C the centred N x B in-bag counts
  Matrix q = Matrix::Zero(centred_counts.cols(), centred_counts.cols());
  q.selfadjointView<Eigen::Lower>().rankUpdate(centred_counts.transpose());
  q.triangularView<Eigen::StrictlyUpper>() = q.transpose();
  return q;
}

Eigen::Index IjForest::block_rows() const { return kBlockRows; }

void IjForest::BlockVariances(RowsRef rows, Eigen::Ref<Vector> v_ij,
                              Eigen::Ref<Vector> correction) const {
  const Eigen::Index m = rows.rows();
  const int b_trees = trees();
  const double n = static_cast<double>(centred_counts_.rows());
  const double inv_b2 = 1.0 / (static_cast<double>(b_trees) * b_trees);

  // tree walks: T_b(x), one column per tree (walks of one tree stay in cache)
  Matrix p(m, b_trees);
  for (int b = 0; b < b_trees; ++b) {
    const RegressionTree& t = trees_[b];
    for (Eigen::Index i = 0; i < m; ++i) p(i, b) = t.Predict(rows.row(i).data());
  }
  // centre over trees: T_b(x) - tbar(x)
  const Vector tbar = p.rowwise().mean();
  p.colwise() -= tbar;
  // bias term: (N / B^2) sum_b (T_b - tbar)^2
  correction = (n * inv_b2) * p.rowwise().squaredNorm();
  // eq. 11: V_IJ = sum_i ((1/B) sum_b (N_bi - 1)(T_b - tbar))^2 = p^T (C^T C) p / B^2: the
  // N x B GEMM contracted once at fit into the B x B count Gram, so a block costs m B^2
  Matrix pq(m, b_trees);
  pq.noalias() = p * count_gram_;
  v_ij = inv_b2 * pq.cwiseProduct(p).rowwise().sum();
}

void IjForest::ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const {
  const Eigen::Index m = rows.rows();
  Vector v_ij(m), correction(m);
  BlockVariances(rows, v_ij, correction);
  // V_IJ-U (or V_IJ), floored, then Omega = sqrt
  if (options_.variance == IjVariance::kCorrected) {
    omega = (v_ij - correction).cwiseMax(kVarianceFloor).cwiseSqrt();
  } else {
    omega = v_ij.cwiseMax(kVarianceFloor).cwiseSqrt();
  }
}

Vector IjForest::ScoredVariance(const Variances& v) const {
  if (options_.variance == IjVariance::kCorrected) return v.v_ij - v.correction;
  return v.v_ij;
}

IjForest::Variances IjForest::ComputeVariances(RowsRef rows) const {
  EVB_THROW_UNLESS(dim_ > 0, "estimator ij is not fitted");
  EVB_THROW_UNLESS(rows.cols() == dim_, "rows have " << rows.cols()
                                                     << " columns but the ij model expects " << dim_);
  Variances v{Vector(rows.rows()), Vector(rows.rows())};
  ForEachBlock(rows.rows(), block_rows(), [&](Eigen::Index begin, Eigen::Index len) {
    BlockVariances(rows.middleRows(begin, len), v.v_ij.segment(begin, len),
                   v.correction.segment(begin, len));
  });
  return v;
}

Matrix IjForest::TreePredictions(RowsRef rows) const {
  EVB_THROW_UNLESS(dim_ > 0, "estimator ij is not fitted");
  EVB_THROW_UNLESS(rows.cols() == dim_, "rows have " << rows.cols()
                                                     << " columns but the ij model expects " << dim_);
  Matrix p(rows.rows(), trees());
  for (int b = 0; b < trees(); ++b)
    for (Eigen::Index i = 0; i < rows.rows(); ++i) p(i, b) = trees_[b].Predict(rows.row(i).data());
  return p;
}

Eigen::MatrixXi IjForest::InBagCounts() const {
  return (centred_counts_.array() + 1.0).round().cast<int>().matrix();
}

int64_t IjForest::cache_bytes() const {
  int64_t bytes = static_cast<int64_t>(centred_counts_.size() + count_gram_.size()) *
                  static_cast<int64_t>(sizeof(double));
  for (const auto& t : trees_) bytes += t.bytes();
  return bytes;
}

void IjForest::Save(ByteWriter& out) const {
  EVB_THROW_UNLESS(dim_ > 0, "estimator ij is not fitted; nothing to save");
  out.Put<uint32_t>(kFormatVersion);
  out.Put<int32_t>(options_.trees);
  out.Put<int32_t>(options_.min_leaf);
  out.Put<double>(options_.max_features);
  out.Put<int32_t>(options_.max_depth);
  out.Put<double>(options_.signal);
  out.Put<int32_t>(static_cast<int32_t>(options_.variance));
  out.Put<uint64_t>(seed_);
  out.Put<int32_t>(dim_);
  out.PutVector(responses_);
  // counts as integers N_bi (exact, half the size of the centred doubles), tree by tree
  const Eigen::MatrixXi counts = InBagCounts();
  out.PutInts(std::vector<int32_t>(counts.data(), counts.data() + counts.size()));
  for (const auto& t : trees_) t.Save(out);
  out.Put<double>(floor_fraction_);
  out.Put<double>(train_omega_median_);
}

void IjForest::Load(ByteReader& in) {
  const auto version = in.Get<uint32_t>();
  if (version != kFormatVersion) {
    throw FormatError("ij model payload version " + std::to_string(version) + ", expected " +
                      std::to_string(kFormatVersion));
  }
  IjForestOptions o;
  o.trees = in.Get<int32_t>();
  o.min_leaf = in.Get<int32_t>();
  o.max_features = in.Get<double>();
  o.max_depth = in.Get<int32_t>();
  o.signal = in.Get<double>();
  o.variance = static_cast<IjVariance>(in.Get<int32_t>());
  try {
    CheckOptions(o);
  } catch (const InputError& e) {
    throw FormatError(std::string("corrupt ij model: ") + e.what());
  }
  const auto seed = in.Get<uint64_t>();
  const auto d = in.Get<int32_t>();
  if (d < 1) throw FormatError("corrupt ij model: dimension " + std::to_string(d));
  Vector y = in.GetVector();
  const auto n = static_cast<int64_t>(y.size());
  if (n < 2 * static_cast<int64_t>(o.min_leaf) || n > kMaxRows || !y.allFinite()) {
    throw FormatError("corrupt ij model: " + std::to_string(n) + " training responses for min leaf " +
                      std::to_string(o.min_leaf) + " (or non-finite)");
  }
  // counts: N x B, non-negative, each tree's column summing to N (a bootstrap of N draws)
  const std::vector<int32_t> counts = in.GetInts();
  if (static_cast<int64_t>(counts.size()) != n * o.trees) {
    throw FormatError("corrupt ij model: " + std::to_string(counts.size()) + " in-bag counts for " +
                      std::to_string(n) + " rows x " + std::to_string(o.trees) + " trees");
  }
  Matrix centred(n, o.trees);
  for (int b = 0; b < o.trees; ++b) {
    int64_t sum = 0;
    for (int64_t i = 0; i < n; ++i) {
      const int32_t c = counts[b * n + i];
      if (c < 0 || c > n) throw FormatError("corrupt ij model: in-bag count " + std::to_string(c));
      sum += c;
      centred(i, b) = c - 1.0;
    }
    if (sum != n) {
      throw FormatError("corrupt ij model: tree " + std::to_string(b) + " in-bag counts sum to " +
                        std::to_string(sum) + ", not N = " + std::to_string(n));
    }
  }
  std::vector<RegressionTree> trees(o.trees);
  for (auto& t : trees) t.Load(in, d);
  const auto floor_fraction = in.Get<double>();
  const auto omega_median = in.Get<double>();
  if (!(floor_fraction >= 0.0 && floor_fraction <= 1.0) || !std::isfinite(omega_median)) {
    throw FormatError("corrupt ij model: floor fraction " + std::to_string(floor_fraction));
  }
  // commit only once everything is valid
  options_ = o;
  seed_ = seed;
  dim_ = d;
  trees_ = std::move(trees);
  centred_counts_ = std::move(centred);
  count_gram_ = CountGram(centred_counts_);
  responses_ = std::move(y);
  floor_fraction_ = floor_fraction;
  train_omega_median_ = omega_median;
}

Description IjForest::Describe() const {
  Description desc;
  desc.emplace_back("estimator", std::string(kKind));
  desc.emplace_back("trees", int64_t{options_.trees});
  desc.emplace_back("min_leaf", int64_t{options_.min_leaf});
  desc.emplace_back("max_features", options_.max_features);
  desc.emplace_back("max_depth", int64_t{options_.max_depth});
  desc.emplace_back("signal", options_.signal);
  desc.emplace_back("variance", std::string(kVarianceNames[static_cast<int>(options_.variance)]));
  if (dim_ == 0) {
    desc.emplace_back("fitted", std::string("no"));
    return desc;
  }
  int64_t nodes = 0, leaves = 0;
  int deepest = 0;
  for (const auto& t : trees_) {
    nodes += t.nodes();
    leaves += t.leaves();
    deepest = std::max(deepest, t.depth());
  }
  desc.emplace_back("features_per_split", int64_t{MakeTreeParams(dim_).features_per_split});
  desc.emplace_back("seed", static_cast<int64_t>(seed_));
  desc.emplace_back("rows", rows());
  desc.emplace_back("dim", int64_t{dim_});
  desc.emplace_back("nodes", nodes);
  desc.emplace_back("mean_leaves_per_tree", static_cast<double>(leaves) / trees());
  desc.emplace_back("deepest_tree", int64_t{deepest});
  desc.emplace_back("floor_fraction", floor_fraction_);
  desc.emplace_back("train_omega_median", train_omega_median_);
  desc.emplace_back("cache_bytes", cache_bytes());
  desc.emplace_back("block_rows", static_cast<int64_t>(block_rows()));
  return desc;
}

std::unique_ptr<SupportEstimator> IjForest::CloneUnfitted() const {
  return std::make_unique<IjForest>(options_);
}

std::unique_ptr<SupportEstimator> MakeIjForest(const EstimatorOptions& options) {
  const IjForestOptions defaults;
  IjForestOptions o;
  o.trees = static_cast<int>(options.GetInt("trees", defaults.trees, 2, kMaxTrees));
  o.min_leaf = static_cast<int>(options.GetInt("min-leaf", defaults.min_leaf, 1, kMaxMinLeaf));
  o.max_features = options.GetDouble("max-features", defaults.max_features, 0.0, 1.0);
  o.max_depth = static_cast<int>(options.GetInt("max-depth", defaults.max_depth, 0, kMaxDepth));
  o.signal = options.GetDouble("signal", defaults.signal, 0.0, kMaxSignal);
  o.variance = options.GetChoice("variance", kVarianceNames[static_cast<int>(defaults.variance)],
                                 {kVarianceNames[0], kVarianceNames[1]}) == kVarianceNames[0]
                   ? IjVariance::kCorrected
                   : IjVariance::kRaw;
  return std::make_unique<IjForest>(o);
}

}  // namespace evb
