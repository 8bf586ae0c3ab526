#include "core/estimators/sieve.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/base/check.h"
#include "core/registry.h"
#include "core/student_t.h"

namespace evb {
namespace {

RowMatrix Gaussian(int n, int d, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  RowMatrix x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  // correlate the columns so the covariance is not the identity
  for (int j = 1; j < d; ++j) x.col(j) += 0.5 * x.col(j - 1);
  return x;
}

std::unique_ptr<Sieve> FitSieve(SieveOptions o, const RowMatrix& x, uint64_t seed = 7) {
  auto dut = std::make_unique<Sieve>(o);
  dut->Fit(x, seed);
  return dut;
}

double Quadratic(const Sieve& dut, const RowMatrix& x, const Eigen::RowVectorXd& row) {
  // direct dense: xi^T (Xi^T Xi + lambda I)^-1 xi with a full-pivot LU
  RowMatrix xi, q;
  dut.basis().Apply(x, &xi);
  dut.basis().Apply(row, &q);
  Matrix gram = xi.transpose() * xi;
  gram.diagonal().array() += dut.options().lambda;
  const Vector v = q.row(0).transpose();
  return v.dot(gram.fullPivLu().solve(v));
}

TEST(SieveTest, Eq9MatchesDirectDenseComputation) {
  const RowMatrix x = Gaussian(600, 5, 1);
  const RowMatrix queries = 2.0 * Gaussian(40, 5, 2);
  // 64 features: the factor's product in one piece; 200: in column blocks of 64 over the
  // triangle (the last one partial), which must give the same Omega
  const std::pair<SieveBasisKind, int> cases[] = {{SieveBasisKind::kLinear, 64}, {SieveBasisKind::kPoly2, 64},
                                                  {SieveBasisKind::kRff, 64},    {SieveBasisKind::kRelu, 64},
                                                  {SieveBasisKind::kRff, 200},   {SieveBasisKind::kRelu, 130}};
  for (const auto& [basis, features] : cases) {
    SieveOptions o;
    o.basis = basis;
    o.features = features;
    o.lambda = 1e-3;
    const auto dut = FitSieve(o, x);
    const int p = dut->basis().output_dim();
    const double t = StudentTQuantile(0.975, 600 - p);
    const Vector omega = dut->Score(queries);
    for (Eigen::Index i = 0; i < queries.rows(); ++i) {
      const double expected = t * dut->sigma_hat() * std::sqrt(Quadratic(*dut, x, queries.row(i)));
      EXPECT_NEAR(omega[i], expected, 1e-9 * expected) << SieveBasisName(basis) << " p " << p << " row " << i;
    }
  }
}

TEST(SieveTest, Float32ScoresAreTheFloat64OnesWithin1e4Relative) {
  // the same fit, scored in float32 and float64, on rows near and far from the data (the
  // bundled environments' worst Omega error is 8e-5: docs/estimators.md "Precision")
  const RowMatrix x = Gaussian(600, 5, 1);
  const RowMatrix queries = 2.0 * Gaussian(40, 5, 2);
  for (auto basis : {SieveBasisKind::kLinear, SieveBasisKind::kPoly2, SieveBasisKind::kRff, SieveBasisKind::kRelu,
                     SieveBasisKind::kPaperLinear}) {
    SieveOptions o;
    o.basis = basis;
    o.features = 200;
    auto dut = FitSieve(o, x);
    const Vector omega64 = dut->Score(queries);
    dut->set_precision(Precision::kFloat32);
    EXPECT_EQ(dut->score_tile_rows(), 1);  // row-stable kernels: no padding to a GEMM tile
    const Vector omega32 = dut->Score(queries);
    EXPECT_NE(omega32, omega64) << SieveBasisName(basis) << ": float32 gave the float64 bits (not its kernels?)";
    for (Eigen::Index i = 0; i < queries.rows(); ++i)
      EXPECT_NEAR(omega32[i], omega64[i], 1e-4 * omega64[i]) << SieveBasisName(basis) << " row " << i;
    // back to float64: the float64 bits again
    dut->set_precision(Precision::kFloat64);
    EXPECT_EQ(dut->Score(queries), omega64);
  }
}

TEST(SieveTest, SigmaHatEstimatesTheUnitNoise) {
  // eps ~ N(0, 1): sigma_hat^2 = RSS / (N - p) has relative std sqrt(2 / (N - p)); allow 5 of them
  const RowMatrix x = Gaussian(3000, 6, 3);
  for (auto basis : {SieveBasisKind::kLinear, SieveBasisKind::kPoly2, SieveBasisKind::kRff}) {
    SieveOptions o;
    o.basis = basis;
    o.features = 100;
    const auto dut = FitSieve(o, x, 11);
    const double dof = 3000.0 - dut->basis().output_dim();
    EXPECT_NEAR(dut->sigma_hat() * dut->sigma_hat(), 1.0, 5.0 * std::sqrt(2.0 / dof)) << SieveBasisName(basis);
  }
}

TEST(SieveTest, PropB2LinearBasisIsLeveragePlusMahalanobis) {
  const int n = 500, d = 4;
  const RowMatrix x = Gaussian(n, d, 5);
  SieveOptions o;
  o.basis = SieveBasisKind::kLinear;
  o.lambda = 0.0;
  const auto dut = FitSieve(o, x);
  const Eigen::RowVectorXd mean = x.colwise().mean();
  const RowMatrix centred = x.rowwise() - mean;
  const Matrix cov = centred.transpose() * centred / n;  // the (1/N) covariance S
  const double scale = StudentTQuantile(0.975, n - (d + 1)) * dut->sigma_hat();
  const RowMatrix queries = 3.0 * Gaussian(25, d, 6);
  const Vector omega = dut->Score(queries);
  for (Eigen::Index i = 0; i < queries.rows(); ++i) {
    const Vector dx = (queries.row(i) - mean).transpose();
    const double expected = 1.0 / n + dx.dot(cov.ldlt().solve(dx)) / n;
    const double got = std::pow(omega[i] / scale, 2);
    EXPECT_NEAR(got, expected, 1e-10 * expected);
  }
}

TEST(SieveTest, PaperLinearIsTheCodeReleaseVariant) {
  RowMatrix x = Gaussian(400, 3, 8);
  x.array() += 2.0;  // raw rows, not centred: no intercept means the mean matters
  SieveOptions o;
  o.basis = SieveBasisKind::kPaperLinear;
  o.lambda = 0.0;
  const auto dut = FitSieve(o, x);
  EXPECT_FALSE(dut->standardize_input());
  EXPECT_EQ(dut->reward_power(), 2.0);
  EXPECT_EQ(dut->default_tau(), 1.0);
  EXPECT_EQ(dut->basis().output_dim(), 3);
  const Matrix gram = x.transpose() * x;
  const RowMatrix queries = Gaussian(10, 3, 9);
  const Vector omega = dut->Score(queries);
  for (Eigen::Index i = 0; i < queries.rows(); ++i) {
    const Vector q = queries.row(i).transpose();
    const double expected = 5.0 * dut->sigma_hat() * std::sqrt(q.dot(gram.ldlt().solve(q)));
    EXPECT_NEAR(omega[i], expected, 1e-10 * expected);
  }
}

TEST(SieveTest, BasisDimensions) {
  const RowMatrix x = Gaussian(50, 4, 10);
  EXPECT_EQ(SieveBasis::Fit(SieveBasisKind::kLinear, x, 0, 0, 1).output_dim(), 5);
  EXPECT_EQ(SieveBasis::Fit(SieveBasisKind::kPoly2, x, 0, 0, 1).output_dim(), 1 + 4 + 10);
  EXPECT_EQ(SieveBasis::Fit(SieveBasisKind::kRff, x, 32, 0, 1).output_dim(), 33);
  EXPECT_EQ(SieveBasis::Fit(SieveBasisKind::kRelu, x, 16, 0, 1).output_dim(), 17);
  EXPECT_EQ(SieveBasis::Fit(SieveBasisKind::kPaperLinear, x, 0, 0, 1).output_dim(), 4);
  // poly2 holds every product x_i x_j with i <= j after [1, x]
  const SieveBasis poly = SieveBasis::Fit(SieveBasisKind::kPoly2, x, 0, 0, 1);
  RowMatrix xi;
  poly.Apply(x.topRows(1), &xi);
  EXPECT_DOUBLE_EQ(xi(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(xi(0, 5), x(0, 0) * x(0, 0));
  EXPECT_DOUBLE_EQ(xi(0, 6), x(0, 0) * x(0, 1));
  EXPECT_DOUBLE_EQ(xi(0, 14), x(0, 3) * x(0, 3));
}

TEST(SieveTest, RffFeaturesApproximateTheGaussianKernel) {
  // E[(2/L) sum cos(w.x + b) cos(w.y + b)] = exp(-|x - y|^2 / (2 l^2)); with L = 20000 the
  // Monte Carlo error is about 1/sqrt(L) = 0.007
  const RowMatrix x = Gaussian(3, 3, 12);
  const SieveBasis rff = SieveBasis::Fit(SieveBasisKind::kRff, x, 20000, 1.5, 13);
  RowMatrix xi;
  rff.Apply(x, &xi);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double k = xi.row(i).tail(20000).dot(xi.row(j).tail(20000));
      const double expected = std::exp(-(x.row(i) - x.row(j)).squaredNorm() / (2 * 1.5 * 1.5));
      EXPECT_NEAR(k, expected, 0.04);
    }
}

TEST(SieveTest, MedianHeuristicMatchesBruteForce) {
  const RowMatrix x = Gaussian(31, 3, 14);
  std::vector<double> d;
  for (int i = 0; i < 31; ++i)
    for (int j = i + 1; j < 31; ++j) d.push_back((x.row(i) - x.row(j)).norm());
  std::sort(d.begin(), d.end());
  EXPECT_DOUBLE_EQ(MedianPairwiseDistance(x, 1000, 1), d[d.size() / 2]);
}

TEST(SieveTest, RankDeficientWithoutRidgeIsRefused) {
  RowMatrix x = Gaussian(100, 3, 15);
  x.col(2) = x.col(1);  // a duplicated column makes X^T X singular
  SieveOptions o;
  o.basis = SieveBasisKind::kLinear;
  o.lambda = 0.0;
  Sieve dut(o);
  try {
    dut.Fit(x, 1);
    FAIL() << "a singular Gram matrix was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--lambda"), std::string::npos) << e.what();
  }
  o.lambda = 1e-3;
  Sieve ridged(o);
  EXPECT_NO_THROW(ridged.Fit(x, 1));
}

TEST(SieveTest, TooFewRowsForTheBasisIsRefused) {
  SieveOptions o;
  o.basis = SieveBasisKind::kRff;
  o.features = 200;
  Sieve dut(o);
  EXPECT_THROW(dut.Fit(Gaussian(150, 3, 16), 1), InputError);
}

TEST(SieveTest, DeterministicForASeed) {
  const RowMatrix x = Gaussian(300, 4, 17);
  const RowMatrix q = Gaussian(20, 4, 18);
  SieveOptions o;
  o.features = 50;
  const Vector a = FitSieve(o, x, 3)->Score(q);
  const Vector b = FitSieve(o, x, 3)->Score(q);
  const Vector c = FitSieve(o, x, 4)->Score(q);
  EXPECT_EQ(a, b);
  EXPECT_GT((a - c).norm(), 1e-6);
}

TEST(SieveTest, ParallelBlocksEqualSerialRows) {
  const RowMatrix x = Gaussian(500, 4, 19);
  const RowMatrix q = Gaussian(2000, 4, 20);
  SieveOptions o;
  o.features = 40;
  const auto dut = FitSieve(o, x);
  const Vector all = dut->Score(q);
  for (Eigen::Index i = 0; i < q.rows(); i += 97) {
    EXPECT_NEAR(dut->Score(q.row(i))[0], all[i], 1e-12 * all[i]);
  }
}

TEST(SieveTest, SaveLoadIsBitIdenticalAndCorruptionIsRefused) {
  const RowMatrix x = Gaussian(300, 4, 21);
  const RowMatrix q = Gaussian(50, 4, 22);
  for (auto basis : {SieveBasisKind::kLinear, SieveBasisKind::kPoly2, SieveBasisKind::kRff, SieveBasisKind::kRelu,
                     SieveBasisKind::kPaperLinear}) {
    SieveOptions o;
    o.basis = basis;
    o.features = 30;
    const auto dut = FitSieve(o, x);
    ByteWriter out;
    dut->Save(out);
    Sieve loaded;
    ByteReader in(out.bytes());
    loaded.Load(in);
    in.ExpectEnd();
    EXPECT_EQ(dut->Score(q), loaded.Score(q)) << SieveBasisName(basis);
    // truncated payload
    std::vector<uint8_t> cut(out.bytes().begin(), out.bytes().end() - 9);
    ByteReader cut_in(cut);
    Sieve broken;
    EXPECT_THROW(broken.Load(cut_in), FormatError);
  }
}

TEST(SieveTest, OptionsAreValidated) {
  EXPECT_THROW(MakeSieve({{"basis", "cubic"}}), InputError);
  EXPECT_THROW(MakeSieve({{"features", "0"}}), InputError);
  EXPECT_THROW(MakeSieve({{"lambda", "-1"}}), InputError);
  EXPECT_THROW(MakeSieve({{"lambda", "abc"}}), InputError);
  const EstimatorOptions options{{"basis", "poly2"}, {"trees", "10"}};
  MakeSieve(options);
  try {
    options.RejectUnused("evb");
    FAIL() << "an option of another estimator was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--trees"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace evb
