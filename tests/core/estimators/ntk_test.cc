#include "core/estimators/ntk.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/base/check.h"
#include "core/registry.h"

namespace evb {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kEps = std::numeric_limits<double>::epsilon();

RowMatrix RandomRows(Eigen::Index n, Eigen::Index d, uint64_t seed, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, scale);
  RowMatrix x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  return x;
}

// independent reference: tracks the 2 x 2 covariances (xx, xy, yy) of every layer through the
// arc-cosine formulas, with std::sin and no closed-form diagonal
double DirectTheta(const Vector& x, const Vector& y, int depth, double beta) {
  const double d = static_cast<double>(x.size()), b2 = beta * beta;
  double sxx = x.dot(x) / d + b2, syy = y.dot(y) / d + b2, sxy = x.dot(y) / d + b2;
  double txy = sxy;
  auto arc1 = [](double a, double b, double c) {  // E[phi(u) phi(v)] for phi = sqrt(2) relu
    const double cosine = std::max(-1.0, std::min(1.0, c / std::sqrt(a * b)));
    const double t = std::acos(cosine);
    return std::sqrt(a * b) / kPi * (std::sin(t) + (kPi - t) * std::cos(t));
  };
  auto arc0 = [](double a, double b, double c) {  // E[phi'(u) phi'(v)]
    const double cosine = std::max(-1.0, std::min(1.0, c / std::sqrt(a * b)));
    return (kPi - std::acos(cosine)) / kPi;
  };
  for (int h = 1; h <= depth; ++h) {
    const double dxy = arc0(sxx, syy, sxy);
    const double nxx = arc1(sxx, sxx, sxx) + b2, nyy = arc1(syy, syy, syy) + b2;
    const double nxy = arc1(sxx, syy, sxy) + b2;
    txy = txy * dxy + nxy;
    sxx = nxx;
    syy = nyy;
    sxy = nxy;
  }
  return txy;
}

Vector Row(const RowMatrix& m, Eigen::Index i) { return m.row(i).transpose(); }

NtkOptions Options(int depth, double lambda, int64_t inducing, double bias) {
  NtkOptions o;
  o.depth = depth;
  o.lambda = lambda;
  o.inducing = inducing;
  o.bias = bias;
  return o;
}

std::vector<uint8_t> Saved(const Ntk& dut) {
  ByteWriter out;
  dut.Save(out);
  return out.bytes();
}

// exposes the protected block scorer
class NtkProbe : public Ntk {
 public:
  using Ntk::Ntk;
  using Ntk::ScoreBlock;
};

// ---------------------------------------------------------------------------------------------
// kernel

TEST(NtkKernelTest, MatchesDirectRecursion) {
  const RowMatrix a = RandomRows(25, 6, 1, 1.3), b = RandomRows(17, 6, 2, 0.8);
  for (int depth = 1; depth <= 4; ++depth) {
    for (double beta : {0.0, 0.7}) {
      const NtkKernel dut(depth, beta);
      const Matrix cross = dut.Cross(a, b);
      // off-diagonal pairs: a few roundings per layer, amplified by acos' slope 1/sin t
      for (Eigen::Index i = 0; i < a.rows(); ++i)
        for (Eigen::Index j = 0; j < b.rows(); ++j) {
          const double want = DirectTheta(Row(a, i), Row(b, j), depth, beta);
          EXPECT_NEAR(cross(i, j), want, 1e-11 * std::abs(want)) << depth << " " << beta;
        }
      // closed-form diagonal equals the recursion with t = 0
      const Vector diag = dut.Diagonal(a);
      for (Eigen::Index i = 0; i < a.rows(); ++i) {
        const double want = DirectTheta(Row(a, i), Row(a, i), depth, beta);
        EXPECT_NEAR(diag[i], want, 1e-13 * want);
      }
      // Cross(x, x) reaches the diagonal through acos near 1: t carries ~sqrt(8 eps) ~ 4e-8,
      // so each layer's dSigma may be off by 4e-8 / pi
      const Matrix self = dut.Cross(a, a);
      for (Eigen::Index i = 0; i < a.rows(); ++i)
        EXPECT_NEAR(self(i, i), diag[i], depth * 2e-8 * diag[i]);
    }
  }
}

TEST(NtkKernelTest, DepthOneClosedForm) {
  // with x~ = (x / sqrt(d), beta): Theta^1 = |x~||y~| / pi (sin t + 2 (pi - t) cos t) + beta^2
  const RowMatrix a = RandomRows(12, 5, 3), b = RandomRows(9, 5, 4, 2.0);
  for (double beta : {0.0, 0.5}) {
    const Matrix cross = NtkKernel(1, beta).Cross(a, b);
    for (Eigen::Index i = 0; i < a.rows(); ++i)
      for (Eigen::Index j = 0; j < b.rows(); ++j) {
        const double d = 5.0, b2 = beta * beta;
        const double nx = std::sqrt(a.row(i).squaredNorm() / d + b2);
        const double ny = std::sqrt(b.row(j).squaredNorm() / d + b2);
        const double c = (a.row(i).dot(b.row(j)) / d + b2) / (nx * ny);
        const double t = std::acos(c);
        const double want = nx * ny / kPi * (std::sin(t) + 2.0 * (kPi - t) * c) + b2;
        EXPECT_NEAR(cross(i, j), want, 1e-12 * std::abs(want) + 1e-15);
      }
  }
}

TEST(NtkKernelTest, SymmetricAndPositiveSemidefinite) {
  const RowMatrix x = RandomRows(80, 4, 5), y = RandomRows(30, 4, 6);
  const NtkKernel dut(3, 0.4);
  const Matrix gram = dut.Gram(x);
  EXPECT_EQ((gram - gram.transpose()).cwiseAbs().maxCoeff(), 0.0);
  // Gram's lower triangle is Cross on the same pairs (SYRK vs GEMM rounding only)
  const Matrix cross_xx = dut.Cross(x, x);
  for (Eigen::Index j = 0; j < x.rows(); ++j)
    for (Eigen::Index i = j + 1; i < x.rows(); ++i)
      EXPECT_NEAR(gram(i, j), cross_xx(i, j), 1e-11 * std::abs(gram(i, j)));
  const Matrix xy = dut.Cross(x, y), yx = dut.Cross(y, x);
  EXPECT_LE((xy - yx.transpose()).cwiseAbs().maxCoeff(), 1e-12 * xy.cwiseAbs().maxCoeff());
  // eigenvalues >= 0 up to the rounding of an n x n symmetric eigensolve, n eps max|Theta|
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(gram);
  EXPECT_GE(eig.eigenvalues().minCoeff(), -10.0 * x.rows() * kEps * gram.cwiseAbs().maxCoeff());
  // distinct rows: strictly positive definite (Jacot et al.)
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
}

// empirical NTK of finite random networks in the documented parametrisation: mean over nets
// converges to Theta with O(1 / width) bias and O(1 / sqrt(width * nets)) standard error
TEST(NtkKernelTest, MatchesEmpiricalNtkOfWideNetworks) {
  constexpr int kDepth = 2, kWidth = 512, kNets = 32, kD = 4;
  constexpr double kBeta = 0.6;
  const RowMatrix pts = RandomRows(2, kD, 7);
  const Vector x = Row(pts, 0), y = Row(pts, 1);
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal;
  auto gaussian = [&](Eigen::Index r, Eigen::Index c) {
    Matrix m(r, c);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
    return m;
  };
  const double pairs[3][2] = {{0, 0}, {0, 1}, {1, 1}};
  std::vector<std::vector<double>> samples(3);
  for (int net = 0; net < kNets; ++net) {
    std::vector<Matrix> w;
    std::vector<Vector> b;
    for (int l = 0; l <= kDepth; ++l) {
      const Eigen::Index in = l == 0 ? kD : kWidth, out = l == kDepth ? 1 : kWidth;
      w.push_back(gaussian(out, in));
      b.push_back(gaussian(out, 1));
    }
    // forward: a^0 = x, h^{l+1} = W^l a^l / sqrt(n_l) + beta b^l, a^l = sqrt(2) relu(h^l)
    auto forward = [&](const Vector& input, std::vector<Vector>& acts, std::vector<Vector>& deriv) {
      acts = {input};
      deriv.clear();
      for (int l = 0; l < kDepth; ++l) {
        const Vector h = w[l] * acts.back() / std::sqrt(double(acts.back().size())) + kBeta * b[l];
        acts.push_back(std::sqrt(2.0) * h.cwiseMax(0.0));
        deriv.push_back((h.array() > 0.0).cast<double>() * std::sqrt(2.0));
      }
    };
    // backward: g^{D+1} = 1, g^l = phi'(h^l) * W^l^T g^{l+1} / sqrt(n_l)
    auto backward = [&](const std::vector<Vector>& deriv) {
      std::vector<Vector> g(kDepth + 1);
      g[kDepth] = Vector::Ones(1);
      for (int l = kDepth - 1; l >= 0; --l)
        g[l] = deriv[l].cwiseProduct(w[l + 1].transpose() * g[l + 1]) / std::sqrt(double(kWidth));
      return g;  // g[l] = df / dh^{l+1}
    };
    std::vector<Vector> ax, ay, dx, dy;
    forward(x, ax, dx);
    forward(y, ay, dy);
    const auto gx = backward(dx), gy = backward(dy);
    const std::vector<Vector>* acts[2] = {&ax, &ay};
    const std::vector<Vector>* grads[2] = {&gx, &gy};
    for (int p = 0; p < 3; ++p) {
      const int u = int(pairs[p][0]), v = int(pairs[p][1]);
      // Theta_emp = sum_l (g^{l+1}(u).g^{l+1}(v)) (a^l(u).a^l(v) / n_l + beta^2)
      double theta = 0.0;
      for (int l = 0; l <= kDepth; ++l) {
        const double n_l = double((*acts[u])[l].size());
        theta += (*grads[u])[l].dot((*grads[v])[l]) *
                 ((*acts[u])[l].dot((*acts[v])[l]) / n_l + kBeta * kBeta);
      }
      samples[p].push_back(theta);
    }
  }
  const NtkKernel dut(kDepth, kBeta);
  const Matrix want = dut.Cross(pts, pts);
  for (int p = 0; p < 3; ++p) {
    double mean = 0.0, sq = 0.0;
    for (double s : samples[p]) mean += s / kNets;
    for (double s : samples[p]) sq += (s - mean) * (s - mean) / (kNets - 1);
    const double se = std::sqrt(sq / kNets);
    const double analytic = want(int(pairs[p][0]), int(pairs[p][1]));
    // 4 standard errors plus a finite-width bias of a few D / width
    EXPECT_NEAR(mean, analytic, 4.0 * se + 4.0 * kDepth / kWidth * analytic) << "pair " << p;
    // the check has teeth: the error bar is a few percent of Theta
    EXPECT_LT(4.0 * se, 0.1 * analytic);
  }
}

// ---------------------------------------------------------------------------------------------
// exact variance

struct DenseReference {
  Matrix k_plus_r;  // K + r I from DirectTheta
  Eigen::LDLT<Matrix> ldlt;
  double cond = 0.0;
};

DenseReference Reference(const RowMatrix& x, int depth, double beta, double ridge) {
  DenseReference ref;
  const Eigen::Index n = x.rows();
  ref.k_plus_r.resize(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      ref.k_plus_r(i, j) = DirectTheta(Row(x, i), Row(x, j), depth, beta) + (i == j ? ridge : 0.0);
  ref.ldlt.compute(ref.k_plus_r);
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(ref.k_plus_r);
  ref.cond = eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff();
  return ref;
}

double DirectVariance(const RowMatrix& x, const DenseReference& ref, const Vector& q, int depth,
                      double beta) {
  Vector k(x.rows());
  for (Eigen::Index i = 0; i < x.rows(); ++i) k[i] = DirectTheta(Row(x, i), q, depth, beta);
  return DirectTheta(q, q, depth, beta) - k.dot(ref.ldlt.solve(k));
}

TEST(NtkTest, ExactVarianceMatchesDenseSolve) {
  const RowMatrix x = RandomRows(150, 5, 11);
  Ntk dut(Options(3, 1e-3, 0, 0.8));
  dut.Fit(x, 1);
  ASSERT_EQ(dut.mode(), Ntk::Mode::kExact);
  const double ridge = 1e-3 * NtkKernel(3, 0.8).Diagonal(x).mean();
  EXPECT_DOUBLE_EQ(dut.ridge(), ridge);
  const DenseReference ref = Reference(x, 3, 0.8, ridge);
  // random points, points near training rows, far points
  RowMatrix q(60, 5);
  q.topRows(30) = RandomRows(30, 5, 12);
  q.middleRows(30, 20) = x.topRows(20) + RandomRows(20, 5, 13, 0.05);
  q.bottomRows(10) = RandomRows(10, 5, 14, 6.0);
  const Vector omega = dut.Score(q);
  for (Eigen::Index i = 0; i < q.rows(); ++i) {
    const double want = DirectVariance(x, ref, Row(q, i), 3, 0.8);
    const double theta_qq = DirectTheta(Row(q, i), Row(q, i), 3, 0.8);
    // a backward-stable solve loses cond(K + r I) eps relative to Theta(x, x); 100 x slack
    EXPECT_NEAR(omega[i] * omega[i], std::max(want, 0.0), 100.0 * ref.cond * kEps * theta_qq) << i;
    EXPECT_GE(omega[i], 0.0);
  }
}

TEST(NtkTest, TrainingRowsBelowRidgeAndFarPointsLarge) {
  const RowMatrix x = RandomRows(120, 4, 21);
  Ntk dut(Options(2, 1e-2, 0, 1.0));
  dut.Fit(x, 1);
  const double r = dut.ridge();
  const DenseReference ref = Reference(x, 2, 1.0, r);
  const Matrix inv = ref.ldlt.solve(Matrix::Identity(x.rows(), x.rows()));
  const Vector omega = dut.Score(x);
  const Vector theta = dut.kernel().Diagonal(x);
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    // at a training row v_i = r - r^2 [(K + r I)^-1]_ii, in [0, r]
    const double want = r - r * r * inv(i, i);
    const double tol = 100.0 * ref.cond * kEps * theta[i] + 4e-8 * theta[i];  // + acos at c = 1
    EXPECT_NEAR(omega[i] * omega[i], want, tol) << i;
    EXPECT_LE(omega[i] * omega[i], r + tol);
  }
  // far away (|x| ~ 30 sqrt(d)) almost none of the prior variance is explained
  const RowMatrix far = RandomRows(20, 4, 22, 30.0);
  const Vector omega_far = dut.Score(far);
  const Vector theta_far = dut.kernel().Diagonal(far);
  for (Eigen::Index i = 0; i < far.rows(); ++i) {
    EXPECT_GT(omega_far[i], 30.0 * std::sqrt(r));
    EXPECT_GT(omega_far[i] * omega_far[i], 0.02 * theta_far[i]);
  }
}

// ---------------------------------------------------------------------------------------------
// nystrom

TEST(NtkTest, NystromWithAllRowsEqualsExact) {
  const RowMatrix x = RandomRows(200, 6, 31);
  Ntk exact(Options(3, 1e-3, 0, 0.5)), nys(Options(3, 1e-3, 200, 0.5));
  exact.Fit(x, 5);
  nys.Fit(x, 5);
  ASSERT_EQ(nys.mode(), Ntk::Mode::kNystrom);
  EXPECT_EQ(nys.inducing_points(), 200);
  EXPECT_TRUE(nys.points() == x);  // all rows, sorted back to their order
  RowMatrix q(80, 6);
  q.topRows(40) = RandomRows(40, 6, 32);
  q.bottomRows(40) = x.topRows(40) + RandomRows(40, 6, 33, 0.02);
  const Vector a = exact.Score(q), b = nys.Score(q);
  const Vector theta = exact.kernel().Diagonal(q);
  for (Eigen::Index i = 0; i < q.rows(); ++i) {
    // jitter eps on Theta(Z, Z) moves v by at most 2 (eps / r) Theta(x, x); plus rounding
    const double tol = (2.0 * nys.jitter() / nys.ridge() + 1e-9) * theta[i];
    EXPECT_NEAR(b[i] * b[i], a[i] * a[i], tol) << i;
  }
}

TEST(NtkTest, NystromTrainingRowsBelowRidgePlusResidual) {
  const RowMatrix x = RandomRows(400, 4, 35);
  Ntk dut(Options(2, 1e-3, 120, 1.0));
  dut.Fit(x, 1);
  ASSERT_EQ(dut.inducing_points(), 120);
  // v(x_i) = [Theta - Q](x_i) + var_Q(x_i) <= residual_max + r: the pivoted selection bounds the
  // first term over X, a posterior variance at an observed row is at most the noise r; the jitter
  // eps lowers Q by eps k^T K^-1 (K + eps)^-1 k <= (eps / lambda_min(K_ZZ)) Theta
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(dut.kernel().Gram(dut.points()));
  const double jitter_slack = dut.jitter() / eig.eigenvalues().minCoeff();
  const Vector omega = dut.Score(x);
  const Vector theta = dut.kernel().Diagonal(x);
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    EXPECT_LE(omega[i] * omega[i],
              dut.residual_max() + dut.ridge() + (jitter_slack + 1e-9) * theta[i])
        << i;
  // and the residual left by 120 pivots is well below the prior variance
  EXPECT_LT(dut.residual_max(), 0.5 * theta.minCoeff());
}

TEST(NtkTest, NystromSubsetIsBoundedAndConverges) {
  const RowMatrix x = RandomRows(300, 5, 41);
  RowMatrix q(200, 5);
  q.topRows(100) = RandomRows(100, 5, 42);
  q.bottomRows(100) = x.bottomRows(100) + RandomRows(100, 5, 43, 0.05);
  Ntk exact(Options(3, 1e-3, 0, 1.0));
  exact.Fit(x, 5);
  const Vector a = exact.Score(q);
  const NtkKernel& kernel = exact.kernel();
  const Vector theta = kernel.Diagonal(q);
  std::vector<double> mean_rel_error;
  for (int64_t m : {int64_t{100}, int64_t{200}, int64_t{290}}) {
    Ntk nys(Options(3, 1e-3, m, 1.0));
    nys.Fit(x, 5);  // same seed: the inducing sets are nested (same Fisher-Yates draws)
    const double r = nys.ridge(), eps = nys.jitter();
    const RowMatrix& z = nys.points();
    const Vector b = nys.Score(q);
    // dense references on Z: Q(x, x) = k^T (K_ZZ + eps I)^-1 k and the exact variance of a
    // ridge fit on Z alone, v_Z = Theta - k^T (K_ZZ + r I)^-1 k
    Matrix kzz = kernel.Gram(z);
    const Matrix kzq = kernel.Cross(z, q);
    const Eigen::LDLT<Matrix> jittered(kzz + eps * Matrix::Identity(m, m));
    const Eigen::LDLT<Matrix> ridged(kzz + r * Matrix::Identity(m, m));
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(kzz + eps * Matrix::Identity(m, m));
    const double cond = eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff();
    double rel = 0.0;
    for (Eigen::Index i = 0; i < q.rows(); ++i) {
      const Vector k = kzq.col(i);
      const double vb = b[i] * b[i];
      const double residual = theta[i] - k.dot(jittered.solve(k));
      const double v_z = theta[i] - k.dot(ridged.solve(k));
      ASSERT_TRUE(std::isfinite(b[i]));
      EXPECT_GE(b[i], 0.0);
      // r A^-1 <= I: the DTC variance never exceeds the prior variance
      EXPECT_LE(vb, theta[i] * (1.0 + 1e-12));
      // DTC = residual Theta - Q plus a posterior variance under Q (>= 0)
      EXPECT_GE(vb, residual - 100.0 * cond * kEps * theta[i]) << m << " " << i;
      // Q's posterior on all N rows <= Q's posterior on Z alone, hence v <= v_Z (Z in X);
      // the jitter moves this by at most 2 (eps / r) Theta
      EXPECT_LE(vb, v_z + (2.0 * eps / r + 100.0 * cond * kEps) * theta[i]) << m << " " << i;
      rel += std::abs(b[i] - a[i]) / a[i] / static_cast<double>(q.rows());
    }
    mean_rel_error.push_back(rel);
  }
  // nested inducing sets: the error to the exact Omega shrinks (measured 0.65, 0.19, 0.008)
  EXPECT_LT(mean_rel_error[1], mean_rel_error[0]);
  EXPECT_LT(mean_rel_error[2], mean_rel_error[1]);
  EXPECT_LT(mean_rel_error[2], 0.05);
}

// ---------------------------------------------------------------------------------------------
// determinism, persistence

TEST(NtkTest, DeterministicAndSeeded) {
  const RowMatrix x = RandomRows(150, 4, 51);
  for (int64_t m : {int64_t{0}, int64_t{60}}) {
    Ntk a(Options(2, 1e-3, m, 1.0)), b(Options(2, 1e-3, m, 1.0));
    a.Fit(x, 9);
    b.Fit(x, 9);
    EXPECT_EQ(Saved(a), Saved(b)) << m;
  }
  // pivoted selection is deterministic: below kMaxCandidates rows the seed does not matter
  Ntk c(Options(2, 1e-3, 60, 1.0)), d(Options(2, 1e-3, 60, 1.0));
  c.Fit(x, 9);
  d.Fit(x, 10);
  EXPECT_TRUE(c.points() == d.points());
}

TEST(NtkTest, SaveLoadGivesBitIdenticalScores) {
  const RowMatrix x = RandomRows(220, 5, 61), q = RandomRows(700, 5, 62, 1.5);
  for (int64_t m : {int64_t{0}, int64_t{80}}) {
    Ntk dut(Options(3, 2e-3, m, 0.3));
    dut.Fit(x, 4);
    const std::vector<uint8_t> bytes = Saved(dut);
    Ntk loaded;
    ByteReader in(bytes);
    loaded.Load(in);
    EXPECT_EQ(in.remaining(), 0u);
    EXPECT_EQ(loaded.options().depth, 3);
    EXPECT_EQ(loaded.options().inducing, m);
    EXPECT_EQ(loaded.dim(), 5);
    const Vector a = dut.Score(q), b = loaded.Score(q);
    EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0) << m;
    EXPECT_EQ(Saved(loaded), bytes);
    EXPECT_EQ(loaded.Describe(), dut.Describe());
  }
}

TEST(NtkTest, Float32VarianceIsTheFloat64OneWithinItsRoundingAndSurvivesFitAndLoad) {
  // v = Theta(x, x) - |phi|^2 (+ r |psi|^2): the quadratic forms in float32 are norms of
  // products with the rounded inverse factors, so v's error is relative to Theta(x, x), not to
  // v; without the posterior term (Nystrom) the error near the data would be about r
  const RowMatrix x = RandomRows(220, 5, 71);
  RowMatrix q(90, 5);
  q.topRows(40) = RandomRows(40, 5, 72);
  q.middleRows(40, 40) = x.topRows(40) + RandomRows(40, 5, 73, 0.02);
  q.bottomRows(10) = RandomRows(10, 5, 74, 6.0);
  for (int64_t m : {int64_t{0}, int64_t{80}}) {
    Ntk dut(Options(3, 2e-3, m, 0.3));
    dut.set_precision(Precision::kFloat32);
    dut.Fit(x, 4);  // a fit keeps the precision it was given
    ASSERT_EQ(dut.precision(), Precision::kFloat32) << m;
    const Vector omega32 = dut.Score(q);
    dut.set_precision(Precision::kFloat64);
    const Vector omega64 = dut.Score(q);
    EXPECT_FALSE((omega32.array() == omega64.array()).all()) << m << ": float32 gave the float64 bits";
    const Vector theta = dut.kernel().Diagonal(q);
    for (Eigen::Index i = 0; i < q.rows(); ++i)
      EXPECT_NEAR(omega32[i] * omega32[i], omega64[i] * omega64[i], 2e-5 * theta[i]) << m << " row " << i;
    // a float32 estimator that loads a payload stays float32, with the same bits
    Ntk loaded;
    loaded.set_precision(Precision::kFloat32);
    const std::vector<uint8_t> bytes = Saved(dut);
    ByteReader in(bytes);
    loaded.Load(in);
    EXPECT_EQ(loaded.precision(), Precision::kFloat32);
    const Vector again = loaded.Score(q);
    EXPECT_EQ(std::memcmp(again.data(), omega32.data(), sizeof(double) * q.rows()), 0) << m;
  }
}

TEST(NtkTest, TruncatedOrCorruptedPayloadThrowsFormatError) {
  const RowMatrix x = RandomRows(40, 3, 71);
  for (int64_t m : {int64_t{0}, int64_t{15}}) {
    Ntk dut(Options(2, 1e-3, m, 1.0));
    dut.Fit(x, 4);
    const std::vector<uint8_t> bytes = Saved(dut);
    auto load = [](std::vector<uint8_t> b) {
      Ntk target;
      ByteReader in(b);
      target.Load(in);
    };
    for (size_t cut :
         {size_t{0}, size_t{3}, size_t{20}, size_t{90}, bytes.size() / 2, bytes.size() - 1}) {
      EXPECT_THROW(load(std::vector<uint8_t>(bytes.begin(), bytes.begin() + cut)), FormatError)
          << cut;
    }
    // layout: version u32 @0, depth i32 @4, lambda @8, inducing @16, bias @24, mode u8 @32,
    // rows i64 @33, seed @41, mean diag @49, jitter @57, residual @65, conds @73 @81,
    // points rows u64 @89, cols @97, data @105
    auto corrupt = [&](size_t offset, auto value) {
      std::vector<uint8_t> b = bytes;
      std::memcpy(b.data() + offset, &value, sizeof(value));
      return b;
    };
    EXPECT_THROW(load(corrupt(0, uint32_t{2})), FormatError);
    EXPECT_THROW(load(corrupt(4, int32_t{0})), FormatError);
    EXPECT_THROW(load(corrupt(8, -1.0)), FormatError);
    EXPECT_THROW(load(corrupt(24, std::nan(""))), FormatError);
    EXPECT_THROW(load(corrupt(32, uint8_t{7})), FormatError);
    EXPECT_THROW(load(corrupt(32, static_cast<uint8_t>(m == 0 ? 2 : 1))),
                 FormatError);  // mode vs options
    EXPECT_THROW(load(corrupt(33, int64_t{1})), FormatError);
    EXPECT_THROW(load(corrupt(49, -2.0)), FormatError);
    EXPECT_THROW(load(corrupt(65, -1.0)), FormatError);
    EXPECT_THROW(load(corrupt(89, static_cast<uint64_t>(m == 0 ? 39 : 16))), FormatError);
    EXPECT_THROW(load(corrupt(97, uint64_t{4})), FormatError);
    // first entry of the factor is its diagonal L_00 > 0
    const size_t factor = 105 + sizeof(double) * x.cols() * dut.points().rows() + 8;
    EXPECT_THROW(load(corrupt(factor, -1.0)), FormatError);
    EXPECT_THROW(load(corrupt(factor, std::numeric_limits<double>::infinity())), FormatError);
    EXPECT_NO_THROW(load(bytes));
    // a failed load leaves the estimator as it was
    Ntk kept(Options(2, 1e-3, m, 1.0));
    kept.Fit(x, 4);
    std::vector<uint8_t> bad = corrupt(4, int32_t{0});
    ByteReader in(bad);
    EXPECT_THROW(kept.Load(in), FormatError);
    EXPECT_EQ(Saved(kept), bytes);
  }
}

// ---------------------------------------------------------------------------------------------
// options and input errors

template <typename F>
void ExpectInputError(F f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "expected InputError mentioning " << needle;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(NtkTest, BadOptionsThrowNamingTheOption) {
  ExpectInputError([] { MakeNtk({{"depth", "0"}}); }, "--depth");
  ExpectInputError([] { MakeNtk({{"depth", "two"}}); }, "--depth");
  ExpectInputError([] { MakeNtk({{"lambda", "-1"}}); }, "--lambda");
  ExpectInputError([] { MakeNtk({{"lambda", "nan"}}); }, "--lambda");
  ExpectInputError([] { MakeNtk({{"inducing", "-3"}}); }, "--inducing");
  ExpectInputError([] { MakeNtk({{"bias", "-0.5"}}); }, "--bias");
  ExpectInputError([] { Ntk(Options(0, 1e-3, 0, 1.0)); }, "--depth");
  ExpectInputError([] { Ntk(Options(2, -1.0, 0, 1.0)); }, "--lambda");
  const EstimatorOptions good{
      {"depth", "4"}, {"lambda", "0.01"}, {"inducing", "7"}, {"bias", "0.2"}};
  const auto made = MakeNtk(good);
  const auto& ntk = dynamic_cast<const Ntk&>(*made);
  EXPECT_EQ(ntk.options().depth, 4);
  EXPECT_EQ(ntk.options().lambda, 0.01);
  EXPECT_EQ(ntk.options().inducing, 7);
  EXPECT_EQ(ntk.options().bias, 0.2);
  EXPECT_NO_THROW(good.RejectUnused("ntk"));
  EXPECT_EQ(made->kind(), "ntk");
}

TEST(NtkTest, BadFitInputThrows) {
  ExpectInputError([] { Ntk().Fit(RandomRows(1, 3, 1), 0); }, "at least 2 rows");
  ExpectInputError([] { Ntk(Options(2, 1e-3, 30, 1.0)).Fit(RandomRows(20, 3, 1), 0); },
                   "--inducing");
  RowMatrix nan_rows = RandomRows(10, 3, 1);
  nan_rows(4, 1) = std::nan("");
  ExpectInputError([&] { Ntk().Fit(nan_rows, 0); }, "NaN");
  // duplicate rows make Theta(X, X) singular: without a ridge the factorisation must fail
  RowMatrix dup(30, 3);
  dup.topRows(15) = RandomRows(15, 3, 2);
  dup.bottomRows(15) = dup.topRows(15);
  ExpectInputError([&] { Ntk(Options(2, 0.0, 0, 1.0)).Fit(dup, 0); }, "--lambda");
  EXPECT_NO_THROW(Ntk(Options(2, 1e-3, 0, 1.0)).Fit(dup, 0));
  // with --bias 0 an all-zero row has Theta(x, x) = 0: nothing to fit in either mode
  const RowMatrix zeros = RowMatrix::Zero(10, 3);
  ExpectInputError([&] { Ntk(Options(1, 1e-3, 0, 0.0)).Fit(zeros, 0); }, "--bias");
  ExpectInputError([&] { Ntk(Options(1, 1e-3, 5, 0.0)).Fit(zeros, 0); }, "--bias");
  // unfitted and wrong-width use
  Ntk unfitted;
  ExpectInputError([&] { unfitted.Score(RandomRows(3, 3, 1)); }, "not fitted");
  ByteWriter out;
  ExpectInputError([&] { unfitted.Save(out); }, "unfitted");
  Ntk fitted;
  fitted.Fit(RandomRows(20, 3, 1), 0);
  ExpectInputError([&] { fitted.Score(RandomRows(3, 4, 1)); }, "columns");
}

// ---------------------------------------------------------------------------------------------
// scoring paths, describe, clone

TEST(NtkTest, ParallelScoreEqualsBlocksAndRows) {
  const RowMatrix x = RandomRows(180, 5, 81), q = RandomRows(1000, 5, 82, 1.2);
  for (int64_t m : {int64_t{0}, int64_t{70}}) {
    NtkProbe dut(Options(3, 1e-3, m, 1.0));
    dut.Fit(x, 3);
    const Vector all = dut.Score(q);
    // the same 256-row blocks scored serially are bit-identical
    const Eigen::Index block = dut.block_rows();
    Vector serial(q.rows());
    for (Eigen::Index b = 0; b < q.rows(); b += block) {
      const Eigen::Index len = std::min(block, q.rows() - b);
      dut.ScoreBlock(q.middleRows(b, len), serial.segment(b, len));
    }
    EXPECT_EQ(std::memcmp(all.data(), serial.data(), sizeof(double) * all.size()), 0);
    // one row at a time: a different GEMM path, equal up to the rounding of the quadratic form
    const Vector theta = dut.kernel().Diagonal(q);
    for (Eigen::Index i = 0; i < q.rows(); i += 7) {
      Vector one(1);
      dut.ScoreBlock(q.middleRows(i, 1), one);
      EXPECT_NEAR(one[0] * one[0], all[i] * all[i], 1e-10 * theta[i]) << i;
    }
    // concurrent callers see the same numbers
    std::vector<Vector> out(4);
    std::vector<std::thread> threads;
    for (auto& o : out) threads.emplace_back([&] { o = dut.Score(q); });
    for (auto& t : threads) t.join();
    for (const auto& o : out) EXPECT_TRUE(o == all);
  }
}

TEST(NtkTest, DescribeAndCloneUnfitted) {
  Ntk dut(Options(2, 5e-3, 0, 0.5));
  dut.Fit(RandomRows(60, 3, 91), 2);
  const Description d = dut.Describe();
  auto get = [&](const std::string& key) -> DescValue {
    for (const auto& [k, v] : d)
      if (k == key) return v;
    ADD_FAILURE() << "missing " << key;
    return int64_t{0};
  };
  EXPECT_EQ(std::get<std::string>(get("mode")), "exact");
  EXPECT_EQ(std::get<int64_t>(get("rows")), 60);
  EXPECT_EQ(std::get<int64_t>(get("dim")), 3);
  EXPECT_EQ(std::get<int64_t>(get("depth")), 2);
  EXPECT_EQ(std::get<double>(get("lambda")), 5e-3);
  EXPECT_EQ(std::get<double>(get("ridge")), dut.ridge());
  EXPECT_EQ(std::get<int64_t>(get("cache_bytes")), int64_t{8 * (60 * 3 + 60 * 60)});
  EXPECT_GE(std::get<double>(get("gram_condition_lower_bound")), 1.0);
  const auto clone = dut.CloneUnfitted();
  const auto& c = dynamic_cast<const Ntk&>(*clone);
  EXPECT_EQ(c.dim(), 0);
  EXPECT_EQ(c.mode(), Ntk::Mode::kUnfitted);
  EXPECT_EQ(c.options().depth, 2);
  EXPECT_EQ(c.options().lambda, 5e-3);
  EXPECT_EQ(c.options().bias, 0.5);
}

}  // namespace
}  // namespace evb
