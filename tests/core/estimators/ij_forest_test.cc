#include "core/estimators/ij_forest.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "core/base/check.h"
#include "core/metrics.h"
#include "core/registry.h"

namespace evb {
namespace {

// exposes the protected block kernel for the serial-vs-parallel check
class IjForestProbe : public IjForest {
 public:
  using IjForest::IjForest;
  using IjForest::ScoreBlock;
};

RowMatrix GaussianRows(Eigen::Index n, Eigen::Index d, uint64_t seed, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, scale);
  RowMatrix x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  return x;
}

IjForestOptions SmallOptions() {
  IjForestOptions o;
  o.trees = 40;
  o.min_leaf = 3;
  o.max_features = 0.5;
  o.variance = IjVariance::kCorrected;  // the corrected path exercises the floor as well
  return o;
}

// eq. 11 by plain loops over i and b, from the stored counts and the trees' own predictions
struct Brute {
  double v_ij = 0.0;
  double correction = 0.0;
};
Brute BruteForce(const IjForest& f, const double* x) {
  const Eigen::MatrixXi counts = f.InBagCounts();
  const int b_trees = f.trees();
  const auto n = static_cast<double>(f.rows());
  std::vector<double> t(b_trees);
  double tbar = 0.0;
  for (int b = 0; b < b_trees; ++b) {
    t[b] = f.tree(b).Predict(x);
    tbar += t[b] / b_trees;
  }
  Brute out;
  for (Eigen::Index i = 0; i < f.rows(); ++i) {
    double s = 0.0;
    for (int b = 0; b < b_trees; ++b) s += (counts(i, b) - 1.0) * (t[b] - tbar);
    s /= b_trees;
    out.v_ij += s * s;
  }
  for (int b = 0; b < b_trees; ++b) out.correction += (t[b] - tbar) * (t[b] - tbar);
  out.correction *= n / (static_cast<double>(b_trees) * b_trees);
  return out;
}

// rows around, inside and far from N(0, I) training data
RowMatrix ProbeRows(Eigen::Index d, uint64_t seed) {
  RowMatrix q(60, d);
  q.topRows(20) = GaussianRows(20, d, seed, 0.5);
  q.middleRows(20, 20) = GaussianRows(20, d, seed + 1, 1.0);
  q.bottomRows(20) = GaussianRows(20, d, seed + 2, 4.0);
  return q;
}

class IjForestTest : public ::testing::Test {
 protected:
  void SetUp() override {
    x_ = GaussianRows(300, 4, 11);
    dut_.Fit(x_, 42);
  }
  RowMatrix x_;
  IjForestProbe dut_{SmallOptions()};
};

TEST_F(IjForestTest, VariancesMatchBruteForceEq11) {
  const RowMatrix q = ProbeRows(4, 5);
  const IjForest::Variances v = dut_.ComputeVariances(q);
  const Vector omega = dut_.Score(q);
  int floored = 0;
  for (Eigen::Index r = 0; r < q.rows(); ++r) {
    const Brute brute = BruteForce(dut_, q.row(r).data());
    // sums of at most N*B = 12000 products: rounding is ~1e-12 relative, 1e-10 is safe
    EXPECT_NEAR(v.v_ij[r], brute.v_ij, 1e-10 * brute.v_ij) << "row " << r;
    EXPECT_NEAR(v.correction[r], brute.correction, 1e-10 * brute.correction) << "row " << r;
    // V_IJ-U is a difference: its error scales with V_IJ + correction
    const double v_iju = brute.v_ij - brute.correction;
    const double tol = 1e-10 * (brute.v_ij + brute.correction);
    if (v_iju > IjForest::kVarianceFloor + tol) {
      EXPECT_NEAR(omega[r] * omega[r], v_iju, tol) << "row " << r;
    } else if (v_iju < IjForest::kVarianceFloor - tol) {
      ++floored;
      EXPECT_EQ(omega[r], std::sqrt(IjForest::kVarianceFloor)) << "row " << r;
    }
  }
  EXPECT_LT(floored, q.rows());
  // the score is a genuine, non-constant function of x
  EXPECT_GT(omega.maxCoeff(), omega.minCoeff());
}

TEST_F(IjForestTest, RawVarianceOptionScoresUncorrectedEq11) {
  IjForestOptions o = SmallOptions();
  o.variance = IjVariance::kRaw;
  IjForest raw(o);
  raw.Fit(x_, 42);
  const RowMatrix q = ProbeRows(4, 7);
  const Vector omega = raw.Score(q);
  for (Eigen::Index r = 0; r < q.rows(); ++r) {
    const Brute brute = BruteForce(raw, q.row(r).data());
    EXPECT_NEAR(omega[r] * omega[r], std::max(brute.v_ij, IjForest::kVarianceFloor), 1e-10 * brute.v_ij)
        << "row " << r;
  }
  // same seed, same trees: only the correction differs from the default forest
  const IjForest::Variances v = dut_.ComputeVariances(q);
  EXPECT_EQ(raw.ComputeVariances(q).v_ij, v.v_ij);
  ByteWriter out;
  raw.Save(out);
  ByteReader in(out.bytes());
  IjForest loaded;
  loaded.Load(in);
  EXPECT_EQ(loaded.options().variance, IjVariance::kRaw);
  EXPECT_EQ(loaded.Score(q), omega);
}

TEST_F(IjForestTest, InBagCountsAreBootstrapsOfN) {
  const Eigen::MatrixXi counts = dut_.InBagCounts();
  ASSERT_EQ(counts.rows(), 300);
  ASSERT_EQ(counts.cols(), 40);
  EXPECT_GE(counts.minCoeff(), 0);
  for (int b = 0; b < counts.cols(); ++b) EXPECT_EQ(counts.col(b).sum(), 300) << "tree " << b;
  // distinct in-bag fraction: mean 1 - (1 - 1/N)^N ~ 0.633, sd over 40 trees ~0.028/sqrt(40)
  const double distinct = static_cast<double>((counts.array() > 0).count()) / counts.size();
  EXPECT_NEAR(distinct, 1.0 - std::pow(1.0 - 1.0 / 300, 300), 0.03);
  // the cached centred matrix is exactly N_bi - 1
  EXPECT_EQ((dut_.centred_counts().array() + 1.0).matrix(), counts.cast<double>());
}

TEST_F(IjForestTest, LeavesHoldWeightedMeansOfInBagResponses) {
  const Eigen::MatrixXi counts = dut_.InBagCounts();
  const Vector& y = dut_.responses();
  for (int b = 0; b < dut_.trees(); ++b) {
    const RegressionTree& t = dut_.tree(b);
    std::vector<double> w(t.nodes(), 0.0), s(t.nodes(), 0.0), s_abs(t.nodes(), 0.0);
    for (Eigen::Index i = 0; i < x_.rows(); ++i) {
      const int32_t leaf = t.Leaf(x_.row(i).data());
      w[leaf] += counts(i, b);
      s[leaf] += counts(i, b) * y[i];
      s_abs[leaf] += counts(i, b) * std::abs(y[i]);
    }
    for (int32_t node = 0; node < t.nodes(); ++node) {
      if (t.feature()[node] != RegressionTree::kLeaf) continue;
      // every leaf holds at least min_leaf in-bag draws and predicts their weighted mean
      ASSERT_GE(w[node], 3.0) << "tree " << b << " leaf " << node;
      EXPECT_NEAR(t.value()[node], s[node] / w[node], 1e-13 * s_abs[node] / w[node] + 1e-300)
          << "tree " << b << " leaf " << node;
    }
  }
}

TEST(RegressionTreeTest, InterpolatesNoiseFreeDataWithUnitLeaves) {
  // distinct x, unit weights, min_leaf 1: every leaf is one row, so T(x_i) = y_i exactly
  const RowMatrix x = GaussianRows(64, 1, 3);
  Vector y(64);
  for (int i = 0; i < 64; ++i) y[i] = std::sin(3.0 * x(i, 0)) + 0.1 * i;
  std::mt19937_64 rng(1);
  RegressionTree dut;
  dut.Fit(x, y, std::vector<int32_t>(64, 1), TreeParams{1, 1, 0}, rng);
  EXPECT_EQ(dut.leaves(), 64);
  for (int i = 0; i < 64; ++i) EXPECT_EQ(dut.Predict(x.row(i).data()), y[i]) << "row " << i;
}

TEST(RegressionTreeTest, RespectsDepthAndWeightedLeafSize) {
  const RowMatrix x = GaussianRows(200, 3, 4);
  Vector y = x.col(0) + x.col(1).cwiseAbs2();
  std::vector<int32_t> counts(200);
  std::mt19937_64 rng(2);
  for (auto& c : counts) c = static_cast<int32_t>(UniformBelow(rng, 4));  // 0..3, duplicates
  RegressionTree dut;
  dut.Fit(x, y, counts, TreeParams{6, 3, 4}, rng);
  EXPECT_LE(dut.depth(), 4);
  EXPECT_GT(dut.leaves(), 1);
  std::vector<double> w(dut.nodes(), 0.0);
  for (int i = 0; i < 200; ++i) w[dut.Leaf(x.row(i).data())] += counts[i];
  for (int32_t node = 0; node < dut.nodes(); ++node) {
    if (dut.feature()[node] != RegressionTree::kLeaf) continue;
    EXPECT_GE(w[node], 6.0) << "leaf " << node;
    // children always come after their parent (what makes Load's walk check sufficient)
  }
  for (int32_t node = 0; node < dut.nodes(); ++node) {
    if (dut.feature()[node] == RegressionTree::kLeaf) continue;
    EXPECT_GT(dut.left()[node], node);
    EXPECT_GT(dut.right()[node], node);
  }
}

TEST_F(IjForestTest, SameSeedSameScoresOtherSeedOtherScores) {
  const RowMatrix q = ProbeRows(4, 6);
  IjForest again(SmallOptions());
  again.Fit(x_, 42);
  const Vector a = dut_.Score(q), b = again.Score(q);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0);
  IjForest other(SmallOptions());
  other.Fit(x_, 43);
  const Vector c = other.Score(q);
  EXPECT_GT((a - c).cwiseAbs().maxCoeff(), 1e-6 * a.cwiseAbs().maxCoeff());
  EXPECT_NE(dut_.responses(), other.responses());
}

TEST_F(IjForestTest, ParallelBatchEqualsSerialRows) {
  // 3000 rows: several blocks of block_rows() through TBB, against ScoreBlock on each row
  const RowMatrix q = GaussianRows(3000, 4, 8, 1.5);
  ASSERT_GT(q.rows(), 2 * dut_.block_rows());
  const Vector parallel = dut_.Score(q);
  const IjForest::Variances v = dut_.ComputeVariances(q);
  for (Eigen::Index r = 0; r < q.rows(); ++r) {
    Vector serial(1);
    dut_.ScoreBlock(q.middleRows(r, 1), serial);
    // GEMV vs GEMM summation order: the difference is rounding on V_IJ + correction
    const double tol = 1e-10 * (v.v_ij[r] + v.correction[r]);
    ASSERT_NEAR(serial[0] * serial[0], parallel[r] * parallel[r], tol) << "row " << r;
  }
}

TEST_F(IjForestTest, SaveLoadRoundTripIsBitIdentical) {
  ByteWriter out;
  dut_.Save(out);
  ByteReader in(out.bytes());
  IjForest loaded;
  loaded.Load(in);
  in.ExpectEnd();
  const RowMatrix q = GaussianRows(2000, 4, 9, 2.0);
  const Vector a = dut_.Score(q), b = loaded.Score(q);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0);
  EXPECT_EQ(loaded.Describe(), dut_.Describe());
  ByteWriter again;
  loaded.Save(again);
  EXPECT_EQ(again.bytes(), out.bytes());
}

TEST_F(IjForestTest, TruncatedPayloadIsFormatError) {
  ByteWriter out;
  dut_.Save(out);
  const std::vector<uint8_t>& bytes = out.bytes();
  for (size_t cut : {size_t{0}, size_t{3}, size_t{20}, size_t{60}, bytes.size() / 3,
                     bytes.size() / 2, bytes.size() - 9, bytes.size() - 1}) {
    ByteReader in(bytes.data(), cut);
    IjForest loaded;
    EXPECT_THROW(loaded.Load(in), FormatError) << "cut at " << cut << " of " << bytes.size();
  }
}

TEST_F(IjForestTest, CorruptedPayloadIsFormatErrorAndLeavesModelIntact) {
  ByteWriter out;
  dut_.Save(out);
  const std::vector<uint8_t> good = out.bytes();
  // locate tree 0 in the payload by its own bytes
  ByteWriter tree_bytes;
  dut_.tree(0).Save(tree_bytes);
  const auto it = std::search(good.begin(), good.end(), tree_bytes.bytes().begin(),
                              tree_bytes.bytes().end());
  ASSERT_NE(it, good.end());
  const size_t tree_at = static_cast<size_t>(it - good.begin());
  const size_t n_nodes = static_cast<size_t>(dut_.tree(0).nodes());
  ASSERT_GT(n_nodes, 1u);
  const size_t feature_at = tree_at + 8;
  const size_t left_at = feature_at + 4 * n_nodes + 8 + 8 * n_nodes + 8;
  const size_t right_at = left_at + 4 * n_nodes + 8;
  // header (48 bytes), responses (8 + 8N), then the counts array (8 + 4NB)
  const size_t counts_at = 48 + 8 + 8 * 300 + 8;

  auto corrupt_int = [&](size_t at, int32_t value) {
    std::vector<uint8_t> bad = good;
    std::memcpy(bad.data() + at, &value, sizeof(value));
    return bad;
  };
  int32_t first_count = 0;
  std::memcpy(&first_count, good.data() + counts_at, sizeof(first_count));
  const std::vector<std::pair<std::string, std::vector<uint8_t>>> cases = {
      {"version", corrupt_int(0, 99)},
      {"trees = 0", corrupt_int(4, 0)},
      {"variance = 7", corrupt_int(32, 7)},
      {"root left child = root (a cycle)", corrupt_int(left_at, 0)},
      {"root left child out of bounds", corrupt_int(left_at, 1 << 30)},
      {"root right child negative", corrupt_int(right_at, -7)},
      {"root feature = d", corrupt_int(feature_at, 4)},
      {"root feature = -2", corrupt_int(feature_at, -2)},
      {"in-bag count sum != N", corrupt_int(counts_at, first_count + 1)},
      {"negative in-bag count", corrupt_int(counts_at, -1)},
  };
  const RowMatrix q = ProbeRows(4, 10);
  const Vector before = dut_.Score(q);
  for (const auto& [name, bad] : cases) {
    ByteReader in(bad);
    EXPECT_THROW(dut_.Load(in), FormatError) << name;
  }
  const Vector after = dut_.Score(q);
  EXPECT_EQ(std::memcmp(before.data(), after.data(), sizeof(double) * before.size()), 0);
}

void ExpectOptionError(const EstimatorOptions& options, const std::string& option) {
  try {
    MakeIjForest(options);
    ADD_FAILURE() << "no error for " << option;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(option), std::string::npos) << e.what();
  }
}

TEST(IjForestOptionsTest, BadOptionsNameTheOption) {
  ExpectOptionError({{"trees", "0"}}, "--trees");
  ExpectOptionError({{"trees", "1"}}, "--trees");
  ExpectOptionError({{"trees", "many"}}, "--trees");
  ExpectOptionError({{"max-features", "2"}}, "--max-features");
  ExpectOptionError({{"max-features", "0"}}, "--max-features");
  ExpectOptionError({{"min-leaf", "0"}}, "--min-leaf");
  ExpectOptionError({{"max-depth", "-1"}}, "--max-depth");
  ExpectOptionError({{"signal", "-1"}}, "--signal");
  ExpectOptionError({{"variance", "iju-x"}}, "--variance");
  IjForestOptions o;
  o.trees = 1;
  EXPECT_THROW(IjForest{o}, InputError);
}

TEST(IjForestOptionsTest, ParsesEveryOptionAndConsumesIt) {
  const EstimatorOptions options{{"trees", "17"},      {"min-leaf", "2"}, {"max-features", "0.25"},
                                 {"max-depth", "6"},   {"signal", "0.5"}, {"variance", "ij"}};
  const auto est = MakeIjForest(options);
  EXPECT_NO_THROW(options.RejectUnused("ij"));
  const auto& f = dynamic_cast<const IjForest&>(*est);
  EXPECT_EQ(f.kind(), "ij");
  EXPECT_EQ(f.options().trees, 17);
  EXPECT_EQ(f.options().min_leaf, 2);
  EXPECT_EQ(f.options().max_features, 0.25);
  EXPECT_EQ(f.options().max_depth, 6);
  EXPECT_EQ(f.options().signal, 0.5);
  EXPECT_EQ(f.options().variance, IjVariance::kRaw);
  EXPECT_EQ(dynamic_cast<const IjForest&>(*MakeIjForest({})).options().variance,
            IjVariance::kRaw);
  const auto clone = est->CloneUnfitted();
  EXPECT_EQ(clone->dim(), 0);
  EXPECT_EQ(dynamic_cast<const IjForest&>(*clone).options().trees, 17);
}

TEST(IjForestOptionsTest, TooFewOrBadRowsAreInputErrors) {
  IjForestOptions o;
  o.min_leaf = 5;
  IjForest dut(o);
  try {
    dut.Fit(GaussianRows(9, 3, 1), 1);
    ADD_FAILURE() << "9 rows accepted with min leaf 5";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--min-leaf"), std::string::npos) << e.what();
  }
  RowMatrix bad = GaussianRows(50, 3, 1);
  bad(7, 1) = std::nan("");
  EXPECT_THROW(dut.Fit(bad, 1), InputError);
  EXPECT_THROW(dut.Score(GaussianRows(2, 3, 1)), InputError);  // not fitted
}

TEST_F(IjForestTest, CloneFitsToTheSameModelAndDescribeReports) {
  const auto clone = dut_.CloneUnfitted();
  EXPECT_EQ(clone->dim(), 0);
  clone->Fit(x_, 42);
  const RowMatrix q = ProbeRows(4, 12);
  EXPECT_EQ(clone->Score(q), dut_.Score(q));
  EXPECT_THROW(dut_.Score(GaussianRows(3, 5, 1)), InputError);  // wrong dimension
  const Description desc = dut_.Describe();
  auto find = [&](const std::string& key) -> const DescValue& {
    for (const auto& [k, v] : desc)
      if (k == key) return v;
    ADD_FAILURE() << "no " << key;
    static const DescValue none;
    return none;
  };
  EXPECT_EQ(std::get<int64_t>(find("trees")), 40);
  EXPECT_EQ(std::get<int64_t>(find("rows")), 300);
  EXPECT_EQ(std::get<int64_t>(find("dim")), 4);
  EXPECT_EQ(std::get<int64_t>(find("features_per_split")), 2);
  EXPECT_EQ(std::get<int64_t>(find("cache_bytes")), dut_.cache_bytes());
  const double floor_fraction = std::get<double>(find("floor_fraction"));
  EXPECT_GE(floor_fraction, 0.0);
  EXPECT_LE(floor_fraction, 1.0);
  // the reported fraction is the training rows' floored share
  const IjForest::Variances v = dut_.ComputeVariances(x_);
  const double recount =
      static_cast<double>(((v.v_ij - v.correction).array() < IjForest::kVarianceFloor).count()) / 300;
  EXPECT_EQ(floor_fraction, recount);
}

TEST(IjForestSupportTest, ReportsOmegaOnAndOffTheData) {
  // a report, not a claim: the IJ variance of a forest need not grow off the data (trees
  // extrapolate constants), so only print on/off medians and the AUC for both variances
  const RowMatrix x = GaussianRows(600, 2, 21);
  const RowMatrix on = GaussianRows(400, 2, 22);
  RowMatrix off = GaussianRows(400, 2, 23);
  for (Eigen::Index i = 0; i < off.rows(); ++i) off.row(i) *= 3.5 / off.row(i).norm();  // ring r = 3.5
  for (IjVariance variance : {IjVariance::kCorrected, IjVariance::kRaw}) {
    IjForestOptions o;
    o.trees = 200;
    o.max_features = 1.0;
    o.variance = variance;
    IjForest dut(o);
    dut.Fit(x, 3);
    const Vector omega_on = dut.Score(on), omega_off = dut.Score(off);
    const double auc = Auc(omega_off, omega_on);
    const std::string name = variance == IjVariance::kCorrected ? "iju" : "ij";
    std::cout << "[ report ] --variance " << name << ": median Omega on data "
              << Quantile(omega_on, 0.5) << ", off (r = 3.5) " << Quantile(omega_off, 0.5)
              << ", AUC(off vs on by Omega) " << auc << ", floor fraction " << dut.floor_fraction()
              << "\n";
    ::testing::Test::RecordProperty("auc_off_vs_on_" + name, std::to_string(auc));
    EXPECT_TRUE(omega_on.allFinite() && omega_off.allFinite());
    EXPECT_GE(omega_on.minCoeff(), std::sqrt(IjForest::kVarianceFloor));
  }
}

}  // namespace
}  // namespace evb
