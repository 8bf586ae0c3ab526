#include "core/estimators/kde.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/base/check.h"
#include "core/registry.h"
#include "core/base/serialize.h"

namespace evb {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// n rows of a d-dim mixture of two correlated Gaussians (seeded local generator)
RowMatrix MixtureRows(int n, int d, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Matrix mix = Matrix::Identity(d, d);
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) mix(i, j) += 0.3 * g(rng) / (1.0 + std::abs(i - j));
  RowMatrix rows(n, d);
  for (int r = 0; r < n; ++r) {
    Vector v(d);
    for (int j = 0; j < d; ++j) v[j] = g(rng);
    Vector x = mix * v;
    if (r % 3 == 0) x.array() += 2.5;
    rows.row(r) = x.transpose();
  }
  return rows;
}

// rows around and far from the data: a wider Gaussian cloud plus a few distant points
RowMatrix OffRows(int n, int d, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 3.0);
  RowMatrix rows(n, d);
  for (int r = 0; r < n; ++r)
    for (int j = 0; j < d; ++j) rows(r, j) = g(rng) + (r % 10 == 0 ? 40.0 : 0.0);
  return rows;
}

std::unique_ptr<Kde> FitKde(const RowMatrix& rows, KdeOptions o) {
  auto dut = std::make_unique<Kde>(o);
  dut->Fit(rows, 7);
  return dut;
}

std::vector<uint8_t> SaveBytes(const Kde& kde) {
  ByteWriter w;
  kde.Save(w);
  return w.bytes();
}

std::unique_ptr<Kde> LoadBytes(const std::vector<uint8_t>& bytes) {
  auto kde = std::make_unique<Kde>();
  ByteReader r(bytes);
  kde->Load(r);
  EXPECT_EQ(r.remaining(), 0u);
  return kde;
}

// sample covariance eigenvalues, sorted descending, by an SVD of the centred rows
Vector SvdVariances(const RowMatrix& rows) {
  const RowMatrix c = rows.rowwise() - rows.colwise().mean();
  Eigen::JacobiSVD<Matrix> svd(Matrix(c), 0);
  return svd.singularValues().array().square() / static_cast<double>(rows.rows() - 1);
}

template <typename F>
std::string ErrorText(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

// ---------------------------------------------------------------------------------------------
// kernel-sum paths

TEST(KdeTest, KdTreeMatchesExactWithinReportedBound) {
  const RowMatrix rows = MixtureRows(1500, 3, 1);
  RowMatrix queries(900, 3);
  queries << rows.topRows(450), OffRows(450, 3, 2);
  for (double tol : {1e-2, 1e-4, 1e-8}) {
    KdeOptions o;
    o.bandwidth = KdeBandwidth::kScott;
    o.method = KdeMethod::kKdTree;
    o.tol = tol;
    auto dut = FitKde(rows, o);
    ASSERT_EQ(dut->method_used(), KdeMethod::kKdTree);
    EXPECT_EQ(dut->error_bound(), tol);
    EXPECT_NEAR(std::exp(-0.5 * dut->radius() * dut->radius()), tol, 1e-12 * tol);
    const Vector tree = dut->KernelSums(queries, KdeMethod::kKdTree);
    const Vector exact = dut->KernelSums(queries, KdeMethod::kExact);
    // truncation drops positive terms only, each < tol / N: 0 <= exact - tree <= tol
    // (plus the rounding of a sum of N terms <= 1)
    const double rounding = 2.0 * rows.rows() * kEps;
    double largest = 0.0;
    for (Eigen::Index i = 0; i < queries.rows(); ++i) {
      EXPECT_LE(tree[i], exact[i] + rounding) << i;
      EXPECT_LE(exact[i] - tree[i], tol + rounding) << i;
      largest = std::max(largest, exact[i] - tree[i]);
    }
    // at tol = 1e-2 the truncation is visible, so the test would see a wrong radius
    if (tol == 1e-2) {
      EXPECT_GT(largest, 1e-4);
    }
  }
}

TEST(KdeTest, BruteMatchesExactToRounding) {
  for (int d : {3, 8}) {
    const RowMatrix rows = MixtureRows(1200, d, 3);
    RowMatrix queries(600, d);
    queries << rows.topRows(300), OffRows(300, d, 4);
    KdeOptions o;
    o.bandwidth = KdeBandwidth::kSilverman;
    o.method = KdeMethod::kBrute;
    auto dut = FitKde(rows, o);
    const Vector brute = dut->KernelSums(queries, KdeMethod::kBrute);
    const Vector exact = dut->KernelSums(queries, KdeMethod::kExact);
    // |q|^2 + |u|^2 - 2 q.u has absolute error <= 2 (d + 2) eps (|q|^2 + |u|^2); each term
    // exp(-d2/2) then has relative error <= half that; the sums add N eps
    const RowMatrix uq = dut->Project(queries) * dut->bandwidths().cwiseInverse().asDiagonal();
    const double r2 = uq.rowwise().squaredNorm().maxCoeff() +
                      dut->Project(rows).cwiseQuotient(
                          dut->bandwidths().transpose().replicate(rows.rows(), 1))
                          .rowwise()
                          .squaredNorm()
                          .maxCoeff();
    const double rel = (d + 2) * kEps * r2 + 2.0 * rows.rows() * kEps;
    for (Eigen::Index i = 0; i < queries.rows(); ++i) {
      EXPECT_NEAR(brute[i], exact[i], rel * exact[i] + 1e-300) << "d=" << d << " i=" << i;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// the density

TEST(KdeTest, DensityIntegratesToOneIn1D) {
  const RowMatrix rows = MixtureRows(60, 1, 5);
  KdeOptions o;
  o.bandwidth = KdeBandwidth::kScott;
  o.method = KdeMethod::kExact;
  auto dut = FitKde(rows, o);
  // trapezoid rule on [-15, 20]: spectrally accurate for Gaussians, tails below 1e-20
  const int m = 7001;
  const double lo = -15.0, hi = 20.0, step = (hi - lo) / (m - 1);
  RowMatrix z(m, 1);
  for (int i = 0; i < m; ++i) z(i, 0) = lo + i * step;
  const Vector f = dut->DensityAtProjected(z);
  const double integral = step * (f.sum() - 0.5 * (f[0] + f[m - 1]));
  EXPECT_NEAR(integral, 1.0, 1e-9);
  // the exact 1-D marginal is the same function here
  const Vector marginal = dut->MarginalDensity(0, z.col(0));
  EXPECT_LE((marginal - f).cwiseAbs().maxCoeff(), 1e-14 * f.maxCoeff());
}

TEST(KdeTest, DensityIntegratesToOneIn2DAfterWhitenedProjection) {
  const RowMatrix rows = MixtureRows(40, 4, 6);
  KdeOptions o;
  o.pca = 2;
  o.whiten = true;
  o.bandwidth = KdeBandwidth::kSilverman;
  o.method = KdeMethod::kExact;
  auto dut = FitKde(rows, o);
  const RowMatrix zr = dut->Project(rows);
  const double lo0 = zr.col(0).minCoeff() - 12 * dut->bandwidths()[0];
  const double hi0 = zr.col(0).maxCoeff() + 12 * dut->bandwidths()[0];
  const double lo1 = zr.col(1).minCoeff() - 12 * dut->bandwidths()[1];
  const double hi1 = zr.col(1).maxCoeff() + 12 * dut->bandwidths()[1];
  const int m = 301;
  const double s0 = (hi0 - lo0) / (m - 1), s1 = (hi1 - lo1) / (m - 1);
  RowMatrix z(m * m, 2);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) z.row(i * m + j) << lo0 + i * s0, lo1 + j * s1;
  const Vector f = dut->DensityAtProjected(z);
  // product trapezoid weights; integrating out component 1 must give the exact marginal
  double integral = 0.0;
  Vector over1(m), t0(m);
  for (int i = 0; i < m; ++i) {
    double row = 0.0;
    for (int j = 0; j < m; ++j) row += (j == 0 || j == m - 1 ? 0.5 : 1.0) * f[i * m + j];
    over1[i] = row * s1;
    t0[i] = lo0 + i * s0;
    integral += (i == 0 || i == m - 1 ? 0.5 : 1.0) * row * s0 * s1;
  }
  EXPECT_NEAR(integral, 1.0, 1e-8);
  const Vector marginal = dut->MarginalDensity(0, t0);
  EXPECT_LE((marginal - over1).cwiseAbs().maxCoeff(), 1e-8 * marginal.maxCoeff());
}

TEST(KdeTest, MatchesHandComputationOnThreePoints) {
  RowMatrix rows(3, 1);
  rows << 0.0, 1.0, 3.0;
  KdeOptions o;
  o.bandwidth = KdeBandwidth::kFixed;
  o.fixed_bandwidth = 0.5;
  o.method = KdeMethod::kExact;
  auto dut = FitKde(rows, o);
  // f(x) = (1/3) sum_i exp(-(x - x_i)^2 / (2 h^2)) / (h sqrt(2 pi)), h = 0.5
  const double c = 1.0 / (3.0 * 0.5 * std::sqrt(2.0 * std::numbers::pi));
  RowMatrix x(1, 1);
  x << 0.5;
  const double f_half = c * (2.0 * std::exp(-0.5) + std::exp(-12.5));
  EXPECT_NEAR(dut->Density(x)[0], f_half, 1e-15);
  // f at the rows: x = 1 has the most mass (1 + e^-2 + e^-8 beats 1 + e^-2 + e^-18)
  EXPECT_EQ(dut->ref_row(), 1);
  const double s_ref = (1.0 + std::exp(-2.0) + std::exp(-8.0)) / 3.0;
  EXPECT_NEAR(dut->ref_sum(), s_ref, 1e-15);
  EXPECT_NEAR(dut->log_f_ref(), std::log(c * 3.0 * s_ref), 1e-14);
  // x = 0.5 is denser than every row: Omega is clamped to 0
  EXPECT_EQ(dut->Score(x)[0], 0.0);
  // x = 2: Omega = log S_ref - log S(2), S(2) = (e^-8 + 2 e^-2) / 3
  x << 2.0;
  const double s_two = (std::exp(-8.0) + 2.0 * std::exp(-2.0)) / 3.0;
  EXPECT_NEAR(dut->Score(x)[0], std::log(s_ref) - std::log(s_two), 1e-14);
}

// ---------------------------------------------------------------------------------------------
// bandwidths

TEST(KdeTest, ScottAndSilvermanFollowTheirFormulas) {
  const RowMatrix rows = MixtureRows(800, 5, 8);
  const double n = 800.0;
  // no projection: sigma_j is the sample std of column j
  {
    const RowMatrix c = rows.rowwise() - rows.colwise().mean();
    const Vector sigma = (c.colwise().squaredNorm().transpose() / (n - 1.0)).cwiseSqrt();
    KdeOptions o;
    o.bandwidth = KdeBandwidth::kScott;
    auto scott = FitKde(rows, o);
    o.bandwidth = KdeBandwidth::kSilverman;
    auto silverman = FitKde(rows, o);
    for (int j = 0; j < 5; ++j) {
      EXPECT_NEAR(scott->bandwidths()[j], sigma[j] * std::pow(n, -1.0 / 9.0), 1e-12);
      EXPECT_NEAR(silverman->bandwidths()[j], sigma[j] * std::pow(4.0 / (7.0 * n), 1.0 / 9.0), 1e-12);
    }
  }
  // PCA k = 3: sigma_j = sqrt of the j-th covariance eigenvalue; whitened: sigma_j = 1
  {
    const Vector var = SvdVariances(rows);
    KdeOptions o;
    o.pca = 3;
    o.bandwidth = KdeBandwidth::kScott;
    auto scott = FitKde(rows, o);
    o.whiten = true;
    auto white = FitKde(rows, o);
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(scott->bandwidths()[j], std::sqrt(var[j]) * std::pow(n, -1.0 / 7.0), 1e-10);
      EXPECT_NEAR(white->bandwidths()[j], std::pow(n, -1.0 / 7.0), 1e-10);
    }
  }
}

TEST(KdeTest, CvPicksTheGridMultiplierMaximisingTheHeldOutLikelihood) {
  const RowMatrix rows = MixtureRows(300, 2, 9);
  const int n = 300, k = 2;
  const RowMatrix c = rows.rowwise() - rows.colwise().mean();
  const Vector sigma = (c.colwise().squaredNorm().transpose() / (n - 1.0)).cwiseSqrt();
  const Vector scott = sigma * std::pow(static_cast<double>(n), -1.0 / (k + 4.0));
  const std::vector<double> grid = Kde::CvGrid();
  ASSERT_EQ(grid.size(), 21u);
  EXPECT_DOUBLE_EQ(grid.front(), 1.0 / 16.0);
  EXPECT_DOUBLE_EQ(grid.back(), 2.0);
  // block 1 = leave-one-out; block 40 = 8 folds of consecutive rows (the last one short)
  for (int block : {1, 40}) {
    KdeOptions o;
    o.bandwidth = KdeBandwidth::kCv;
    o.cv_block = block;
    o.method = KdeMethod::kExact;
    auto dut = FitKde(rows, o);
    o.method = KdeMethod::kBrute;
    auto brute = FitKde(rows, o);
    o.method = KdeMethod::kKdTree;
    auto tree = FitKde(rows, o);
    ASSERT_EQ(dut->cv_scores().size(), grid.size());
    // independent: log of the mean of N(x_i; x_j, diag(h^2)) over the rows j outside the fold
    // of i, floored at tol * C(h0) for every h = m * h0 (h0 Scott's h) like the estimator
    double best = -1e300;
    size_t best_g = 0;
    for (size_t g = 0; g < grid.size(); ++g) {
      const Vector h = scott * grid[g];
      const double log_norm = -std::log(2.0 * std::numbers::pi) - std::log(h[0]) - std::log(h[1]);
      const double log_floor =
          std::log(o.tol) - std::log(2.0 * std::numbers::pi) - std::log(scott[0]) - std::log(scott[1]);
      double total = 0.0;
      for (int i = 0; i < n; ++i) {
        double s = 0.0;
        int used = 0;
        for (int j = 0; j < n; ++j) {
          if (j / block == i / block) continue;
          const double a = (rows(i, 0) - rows(j, 0)) / h[0], b = (rows(i, 1) - rows(j, 1)) / h[1];
          s += std::exp(-0.5 * (a * a + b * b));
          ++used;
        }
        total += std::max(std::log(s / used) + log_norm, log_floor);
      }
      const double score = total / n;
      EXPECT_NEAR(dut->cv_scores()[g], score, 1e-10 * std::abs(score)) << block << " " << g;
      EXPECT_NEAR(brute->cv_scores()[g], score, 1e-10 * std::abs(score)) << block << " " << g;
      if (score > best) {
        best = score;
        best_g = g;
      }
    }
    // an interior optimum (so the test checks the argmax, not a grid edge)
    ASSERT_GT(best_g, 0u);
    ASSERT_LT(best_g, grid.size() - 1);
    EXPECT_EQ(dut->cv_multiplier(), grid[best_g]);
    EXPECT_EQ(brute->cv_multiplier(), grid[best_g]);
    EXPECT_EQ(tree->cv_multiplier(), grid[best_g]);
    for (int j = 0; j < k; ++j) EXPECT_NEAR(dut->bandwidths()[j], scott[j] * grid[best_g], 1e-12);
  }
}

TEST(KdeTest, CvBlocksFindTheBandwidthThatTimeCorrelationHides) {
  // rows in time order: 6 slow random walks of 100 steps; leave-one-out sees the neighbouring
  // steps and undersmooths, folds of whole walks smooth over the walks
  std::mt19937_64 rng(31);
  std::normal_distribution<double> g(0.0, 1.0);
  RowMatrix rows(600, 2);
  for (int w = 0; w < 6; ++w) {
    double x = g(rng), y = g(rng);
    for (int t = 0; t < 100; ++t) {
      x = 0.99 * x + 0.005 * g(rng);
      y = 0.99 * y + 0.005 * g(rng);
      rows.row(w * 100 + t) << x, y;
    }
  }
  KdeOptions o;
  o.bandwidth = KdeBandwidth::kCv;
  o.cv_block = 1;
  auto loo = FitKde(rows, o);
  o.cv_block = 100;
  auto folds = FitKde(rows, o);
  EXPECT_GT(folds->cv_multiplier(), 4.0 * loo->cv_multiplier()) << folds->cv_multiplier();
}

// ---------------------------------------------------------------------------------------------
// PCA

TEST(KdeTest, PcaComponentsOrthonormalSortedAndWhitened) {
  const RowMatrix rows = MixtureRows(600, 6, 10);
  KdeOptions o;
  o.pca = 4;
  o.whiten = true;
  o.bandwidth = KdeBandwidth::kScott;
  auto dut = FitKde(rows, o);
  const Matrix& v = dut->basis();
  ASSERT_EQ(v.rows(), 6);
  ASSERT_EQ(v.cols(), 4);
  EXPECT_LE((v.transpose() * v - Matrix::Identity(4, 4)).cwiseAbs().maxCoeff(), 1e-12);
  const Vector& var = dut->component_variance();
  for (int j = 0; j + 1 < 6; ++j) EXPECT_GE(var[j], var[j + 1]);
  const Vector svd = SvdVariances(rows);
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(var[j], svd[j], 1e-10 * svd[0]);
  // whitened projections: zero mean, identity sample covariance
  const RowMatrix z = dut->Project(rows);
  const RowMatrix zc = z.rowwise() - z.colwise().mean();
  const Matrix cov = zc.transpose() * zc / (rows.rows() - 1.0);
  EXPECT_LE(z.colwise().mean().cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((cov - Matrix::Identity(4, 4)).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_NEAR(dut->explained_variance(), svd.head(4).sum() / svd.sum(), 1e-12);
}

TEST(KdeTest, VarianceFractionPicksTheSmallestSufficientK) {
  const RowMatrix rows = MixtureRows(500, 6, 11);
  const Vector var = SvdVariances(rows);
  const double total = var.sum();
  double cum = 0.0;
  for (int k = 1; k <= 6; ++k) {
    const double prev = cum / total;
    cum += var[k - 1];
    const double frac = cum / total;
    // a fraction just above the (k-1) cumulative and one exactly at the k cumulative both need k
    for (double f : {prev + 0.25 * (frac - prev), frac}) {
      KdeOptions o;
      o.pca_variance = std::min(f, 1.0);
      o.bandwidth = KdeBandwidth::kScott;
      auto dut = FitKde(rows, o);
      EXPECT_EQ(dut->components(), k) << "f=" << f;
      EXPECT_GE(dut->explained_variance(), f - 1e-12);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Omega

TEST(KdeTest, OmegaIsNonNegativeZeroAtTheReferenceAndBoundedByTheFloor) {
  const RowMatrix rows = MixtureRows(1000, 4, 12);
  for (KdeMethod m : {KdeMethod::kKdTree, KdeMethod::kBrute, KdeMethod::kExact}) {
    KdeOptions o;
    o.bandwidth = KdeBandwidth::kScott;
    o.method = m;
    auto dut = FitKde(rows, o);
    const Vector on = dut->Score(rows);
    const Vector off = dut->Score(OffRows(500, 4, 13));
    const double cap = dut->omega_max();
    EXPECT_NEAR(cap, std::log(dut->ref_sum() / o.tol), 1e-12);
    EXPECT_GE(on.minCoeff(), 0.0);
    EXPECT_GE(off.minCoeff(), 0.0);
    EXPECT_LE(on.maxCoeff(), cap);
    EXPECT_LE(off.maxCoeff(), cap);
    // the reference row scores 0 (up to the rounding of re-projecting one row)
    EXPECT_LE(on[dut->ref_row()], 1e-12);
    // a far point has no neighbour in range: exactly the floor
    RowMatrix far = RowMatrix::Constant(1, 4, 1e3);
    EXPECT_EQ(dut->Score(far)[0], cap);
    EXPECT_LT(on.mean(), off.mean());
  }
}

TEST(KdeTest, FitIsDeterministic) {
  const RowMatrix rows = MixtureRows(700, 5, 14);
  const RowMatrix q = OffRows(300, 5, 15);
  KdeOptions o;
  o.pca = 3;
  o.bandwidth = KdeBandwidth::kCv;
  auto a = FitKde(rows, o);
  auto b = FitKde(rows, o);
  EXPECT_EQ(SaveBytes(*a), SaveBytes(*b));
  const Vector sa = a->Score(q), sb = b->Score(q);
  EXPECT_EQ(std::memcmp(sa.data(), sb.data(), sizeof(double) * sa.size()), 0);
}

// ---------------------------------------------------------------------------------------------
// payload

TEST(KdeTest, SaveLoadGivesBitIdenticalScores) {
  const RowMatrix rows = MixtureRows(900, 5, 16);
  RowMatrix q(1000, 5);
  q << rows.topRows(500), OffRows(500, 5, 17);
  struct Case {
    int pca;
    bool whiten;
    KdeBandwidth bw;
    KdeMethod method;
  };
  for (const Case& c : {Case{3, true, KdeBandwidth::kCv, KdeMethod::kKdTree},
                        Case{0, false, KdeBandwidth::kScott, KdeMethod::kBrute},
                        Case{2, false, KdeBandwidth::kSilverman, KdeMethod::kExact},
                        Case{0, false, KdeBandwidth::kFixed, KdeMethod::kAuto}}) {
    KdeOptions o;
    o.pca = c.pca;
    o.whiten = c.whiten;
    o.bandwidth = c.bw;
    o.fixed_bandwidth = 0.7;
    o.method = c.method;
    auto dut = FitKde(rows, o);
    const std::vector<uint8_t> bytes = SaveBytes(*dut);
    auto loaded = LoadBytes(bytes);
    EXPECT_EQ(SaveBytes(*loaded), bytes);
    EXPECT_EQ(loaded->dim(), 5);
    EXPECT_EQ(loaded->method_used(), dut->method_used());
    const Vector a = dut->Score(q), b = loaded->Score(q);
    EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0);
    EXPECT_EQ(loaded->Describe(), dut->Describe());
  }
}

TEST(KdeTest, Float32ScoresFollowFloat64AndSurviveSaveLoad) {
  const RowMatrix rows = MixtureRows(900, 5, 16);
  RowMatrix q(1000, 5);
  q << rows.topRows(500), OffRows(500, 5, 17);
  for (const KdeMethod method : {KdeMethod::kBrute, KdeMethod::kAuto}) {
    KdeOptions o;
    o.bandwidth = KdeBandwidth::kScott;
    o.method = method;
    auto dut = FitKde(rows, o);  // Kde's own precision until set: float64
    ASSERT_EQ(dut->precision(), Precision::kFloat64);
    ASSERT_EQ(dut->method_used(), KdeMethod::kBrute);
    const Vector f64 = dut->Score(q);
    dut->set_precision(Precision::kFloat32);
    const Vector f32 = dut->Score(q);
    // the float kernel sum's rounding, relative to the row's exponent scale: log S to ~1e-6, and
    // the rows past the floor exactly at the cap in both
    double worst = 0.0;
    for (Eigen::Index i = 0; i < q.rows(); ++i) {
      worst = std::max(worst, std::abs(f32[i] - f64[i]) / std::max(1.0, f64[i]));
      if (f64[i] == dut->omega_max()) {
        EXPECT_EQ(f32[i], f64[i]) << "row " << i;
      }
    }
    EXPECT_LT(worst, 1e-5) << KdeMethodName(method);
    EXPECT_GT(worst, 0.0) << "float32 gave the float64 bits: not its own kernel";
    EXPECT_GT(dut->cache_bytes(), 0);
    // the payload does not depend on the precision; loaded and set to float32, the same bits
    auto loaded = LoadBytes(SaveBytes(*dut));
    loaded->set_precision(Precision::kFloat32);
    const Vector again = loaded->Score(q);
    EXPECT_EQ(std::memcmp(again.data(), f32.data(), sizeof(double) * f32.size()), 0);
    // and each row alone gives its bits in the batch
    for (const Eigen::Index r : {Eigen::Index{0}, Eigen::Index{499}, Eigen::Index{500}, Eigen::Index{999}})
      EXPECT_EQ(dut->Score(q.middleRows(r, 1))[0], f32[r]) << "row " << r;
  }
}

TEST(KdeTest, Float32ScoresByBruteForceAndIsRefusedOnTheKdTree) {
  const RowMatrix rows = MixtureRows(900, 5, 16);
  KdeOptions tree;
  tree.method = KdeMethod::kKdTree;
  Kde with_tree(tree);
  EXPECT_FALSE(with_tree.supports_float32());
  EXPECT_EQ(with_tree.default_precision(), Precision::kFloat64);
  EXPECT_NE(ErrorText([&] { with_tree.set_precision(Precision::kFloat32); }).find("kde has no float32 scoring"),
            std::string::npos);
  EXPECT_EQ(Kde().default_precision(), Precision::kFloat32);
  // an auto path that float64 resolves to the KD-tree (two components, a small fixed bandwidth)
  KdeOptions narrow;
  narrow.pca = 2;
  narrow.bandwidth = KdeBandwidth::kFixed;
  narrow.fixed_bandwidth = 0.02;
  narrow.tol = 1e-8;
  auto f64 = FitKde(rows, narrow);
  ASSERT_EQ(f64->method_used(), KdeMethod::kKdTree);
  // float32 resolves it to brute force, whose exact sums the KD-tree's are within tol of
  Kde f32(narrow);
  f32.set_precision(Precision::kFloat32);
  f32.Fit(rows, 7);
  EXPECT_EQ(f32.method_used(), KdeMethod::kBrute);
  const RowMatrix q = rows.topRows(200);
  KdeOptions narrow_brute = narrow;
  narrow_brute.method = KdeMethod::kBrute;
  const Vector exact = FitKde(rows, narrow_brute)->Score(q), got = f32.Score(q);
  for (Eigen::Index i = 0; i < q.rows(); ++i)
    EXPECT_LT(std::abs(got[i] - exact[i]), 1e-5 * std::max(1.0, exact[i])) << "row " << i;
  // the float64 KD-tree model refuses float32 afterwards, naming its path
  const std::string error = ErrorText([&] { f64->set_precision(Precision::kFloat32); });
  EXPECT_NE(error.find("float32 scoring runs only on the brute-force path, and this model's path is kdtree"),
            std::string::npos)
      << error;
}

TEST(KdeTest, TruncatedOrCorruptedPayloadsThrowFormatError) {
  const RowMatrix rows = MixtureRows(12, 3, 18);
  KdeOptions o;
  o.bandwidth = KdeBandwidth::kScott;
  o.method = KdeMethod::kKdTree;
  auto dut = FitKde(rows, o);
  const std::vector<uint8_t> bytes = SaveBytes(*dut);
  // every strict prefix
  for (size_t len = 0; len < bytes.size(); ++len) {
    Kde empty;
    ByteReader r(bytes.data(), len);
    EXPECT_THROW(empty.Load(r), FormatError) << "prefix " << len;
  }
  // one field at a time, at the offsets of the layout in Kde::Save
  auto corrupt = [&](size_t offset, const void* value, size_t size) {
    std::vector<uint8_t> b = bytes;
    std::memcpy(b.data() + offset, value, size);
    Kde empty;
    ByteReader r(b);
    EXPECT_THROW(empty.Load(r), FormatError) << "offset " << offset;
  };
  const uint32_t version = 99;
  corrupt(0, &version, 4);
  const uint8_t whiten = 2;
  corrupt(16, &whiten, 1);
  const int32_t rule = 7;
  corrupt(17, &rule, 4);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  corrupt(33, &nan, 8);                  // tol
  const int32_t zero = 0;
  corrupt(41, &zero, 4);                 // CV block
  const int32_t dim = 4;
  corrupt(45, &dim, 4);                  // dimension no longer matches the centre
  const size_t end = bytes.size();
  const double ref = 0.5;
  corrupt(end - 24, &ref, 8);            // reference sum inconsistent with the rows
  const int32_t row = 12;
  corrupt(end - 16, &row, 4);            // reference row out of range
  const int32_t method = 0;
  corrupt(end - 12, &method, 4);         // unresolved method
  const double share = 2.0;
  corrupt(end - 8, &share, 8);           // neighbour share above 1
  const double big = 1e6;
  corrupt(end - 24 - 8 * 3 * 12 + 8 * 3 * dut->ref_row(), &big, 8);  // the reference row itself
  // a payload too short for the counts it claims
  std::vector<uint8_t> b = bytes;
  const uint64_t huge = uint64_t{1} << 40;
  std::memcpy(b.data() + 49, &huge, 8);  // centre length
  Kde empty;
  ByteReader r(b);
  EXPECT_THROW(empty.Load(r), FormatError);
}

// ---------------------------------------------------------------------------------------------
// options and inputs

TEST(KdeTest, BadOptionsThrowInputErrorNamingTheOption) {
  const std::vector<std::pair<EstimatorOptions, std::string>> cases = {
      {{{"pca", "-1"}}, "--pca"},
      {{{"pca", "two"}}, "--pca"},
      {{{"pca-variance", "1.5"}}, "--pca-variance"},
      {{{"pca-variance", "0"}}, "--pca-variance"},
      {{{"pca", "3"}, {"pca-variance", "0.9"}}, "--pca-variance"},
      {{{"bandwidth", "wide"}}, "--bandwidth"},
      {{{"bandwidth", "-0.5"}}, "--bandwidth"},
      {{{"bandwidth", "0"}}, "--bandwidth"},
      {{{"kde-method", "fast"}}, "--kde-method"},
      {{{"tol", "0"}}, "--tol"},
      {{{"tol", "0.5"}}, "--tol"},
      {{{"whiten", "yes"}}, "--whiten"},
      {{{"cv-block", "0"}}, "--cv-block"},
  };
  for (const auto& [opts, name] : cases) {
    const std::string text = ErrorText([&] { MakeKde(opts); });
    EXPECT_NE(text.find(name), std::string::npos) << text;
  }
  // every option parses and is consumed
  EstimatorOptions ok{{"pca", "3"},         {"whiten", ""}, {"bandwidth", "0.25"},
                      {"kde-method", "brute"}, {"tol", "1e-6"}, {"cv-block", "50"}};
  auto est = MakeKde(ok);
  ok.RejectUnused("kde");
  auto* kde = dynamic_cast<Kde*>(est.get());
  ASSERT_NE(kde, nullptr);
  EXPECT_EQ(kde->kind(), "kde");
  EXPECT_EQ(kde->options().pca, 3);
  EXPECT_TRUE(kde->options().whiten);
  EXPECT_EQ(kde->options().bandwidth, KdeBandwidth::kFixed);
  EXPECT_EQ(kde->options().fixed_bandwidth, 0.25);
  EXPECT_EQ(kde->options().method, KdeMethod::kBrute);
  EXPECT_EQ(kde->options().tol, 1e-6);
  EXPECT_EQ(kde->options().cv_block, 50);
}

TEST(KdeTest, BadInputsThrowInputError) {
  KdeOptions o;
  o.bandwidth = KdeBandwidth::kScott;
  Kde dut(o);
  EXPECT_NE(ErrorText([&] { dut.Fit(MixtureRows(2, 3, 19), 1); }).find("at least 3"),
            std::string::npos);
  RowMatrix nan_rows = MixtureRows(20, 3, 20);
  nan_rows(4, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(ErrorText([&] { dut.Fit(nan_rows, 1); }).find("NaN"), std::string::npos);
  RowMatrix constant = MixtureRows(20, 3, 21);
  constant.col(2).setConstant(0.5);
  EXPECT_NE(ErrorText([&] { dut.Fit(constant, 1); }).find("zero variance"), std::string::npos);
  EXPECT_EQ(dut.dim(), 0);  // a failed fit leaves the estimator unfitted
  KdeOptions blocks;
  blocks.cv_block = 20;
  Kde blocky(blocks);
  EXPECT_NE(ErrorText([&] { blocky.Fit(MixtureRows(20, 3, 26), 1); }).find("--cv-block 20"),
            std::string::npos);
  EXPECT_EQ(blocky.dim(), 0);
  KdeOptions big = o;
  big.pca = 5;
  Kde too_many(big);
  EXPECT_NE(ErrorText([&] { too_many.Fit(MixtureRows(20, 3, 22), 1); }).find("--pca 5 exceeds"),
            std::string::npos);
  // unfitted, then wrong width
  EXPECT_THROW(dut.Score(MixtureRows(3, 3, 23)), InputError);
  ByteWriter w;
  EXPECT_THROW(dut.Save(w), InputError);
  dut.Fit(MixtureRows(50, 3, 24), 1);
  EXPECT_THROW(dut.Score(MixtureRows(3, 4, 25)), InputError);
}

// ---------------------------------------------------------------------------------------------
// scoring in parallel

TEST(KdeTest, ParallelScoreEqualsPerRowScoreBlock) {
  for (int d : {3, 8}) {
    const RowMatrix rows = MixtureRows(1500, d, 26);
    RowMatrix q(2100, d);
    q << rows.topRows(1050), OffRows(1050, d, 27);
    for (KdeMethod m : {KdeMethod::kKdTree, KdeMethod::kBrute}) {
      if (d == 8 && m == KdeMethod::kKdTree) continue;  // slow in 8-d at this bandwidth
      KdeOptions o;
      o.bandwidth = KdeBandwidth::kScott;
      o.method = m;
      auto dut = FitKde(rows, o);
      const Vector all = dut->Score(q);  // 9 blocks on TBB
      // a single block goes straight to ScoreBlock: the same bits block by block
      for (Eigen::Index b = 0; b < q.rows(); b += dut->block_rows()) {
        const Eigen::Index len = std::min(dut->block_rows(), q.rows() - b);
        const Vector part = dut->Score(q.middleRows(b, len));
        EXPECT_EQ(std::memcmp(part.data(), all.data() + b, sizeof(double) * len), 0);
      }
      // row by row: identical for the tree; the brute GEMM may round differently by row
      const double tol = m == KdeMethod::kKdTree ? 0.0 : 1e-9;
      for (Eigen::Index i = 0; i < q.rows(); i += 7) {
        EXPECT_NEAR(dut->Score(q.middleRows(i, 1))[0], all[i], tol) << i;
      }
      // concurrent callers on the same const estimator
      std::vector<Vector> out(4);
      std::vector<std::thread> threads;
      for (int t = 0; t < 4; ++t) threads.emplace_back([&, t] { out[t] = dut->Score(q); });
      for (auto& t : threads) t.join();
      for (const Vector& v : out) EXPECT_EQ(std::memcmp(v.data(), all.data(), sizeof(double) * all.size()), 0);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// the rest of the interface

TEST(KdeTest, CloneUnfittedDescribeAndAutoMethod) {
  const RowMatrix rows = MixtureRows(400, 6, 28);
  KdeOptions o;
  o.pca = 3;
  o.bandwidth = KdeBandwidth::kCv;
  auto dut = FitKde(rows, o);
  auto clone = dut->CloneUnfitted();
  EXPECT_EQ(clone->dim(), 0);
  EXPECT_EQ(clone->kind(), "kde");
  clone->Fit(rows, 7);
  EXPECT_EQ(SaveBytes(*dynamic_cast<Kde*>(clone.get())), SaveBytes(*dut));
  const Description desc = dut->Describe();
  auto find = [&](const std::string& key) {
    for (const auto& [name, v] : desc)
      if (name == key) return true;
    return false;
  };
  for (const char* key : {"pca", "whiten", "bandwidth", "cv_block", "rows", "dim", "components",
                          "explained_variance", "h", "cv_multiplier", "log_f_ref", "tol",
                          "kernel_sum_error_bound", "omega_max", "method", "neighbour_fraction",
                          "cache_bytes"}) {
    EXPECT_TRUE(find(key)) << key;
  }
  // auto: the share of rows within the radius, counted independently at the same 64 sampled
  // rows, decides the path (KD-tree iff share * k^2 <= kKdTreeMaxWork)
  std::vector<KdeMethod> picked;
  for (double h : {0.05, 0.3, 2.0}) {
    KdeOptions a;
    a.bandwidth = KdeBandwidth::kFixed;
    a.fixed_bandwidth = h;
    auto fit = FitKde(rows, a);
    const double r2 = fit->radius() * fit->radius();
    double count = 0.0;
    for (int s = 0; s < 64; ++s) {
      const int i = s * 400 / 64;
      for (int j = 0; j < 400; ++j) count += ((rows.row(i) - rows.row(j)).squaredNorm() / (h * h) < r2);
    }
    const double share = count / (64.0 * 400.0);
    EXPECT_NEAR(fit->neighbour_fraction(), share, 1e-12);
    EXPECT_EQ(fit->method_used(),
              share * 36 <= Kde::kKdTreeMaxWork ? KdeMethod::kKdTree : KdeMethod::kBrute);
    EXPECT_EQ(fit->error_bound(), fit->method_used() == KdeMethod::kKdTree ? a.tol : 0.0);
    picked.push_back(fit->method_used());
  }
  EXPECT_EQ(picked.front(), KdeMethod::kKdTree);
  EXPECT_EQ(picked.back(), KdeMethod::kBrute);
}

}  // namespace
}  // namespace evb
