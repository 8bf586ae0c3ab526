#include "core/estimators/ntk.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/base/check.h"
#include "core/registry.h"

namespace evb {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInvPi = 1.0 / kPi;
constexpr uint32_t kFormatVersion = 1;
// a cholesky pivot L_ii^2 below this fraction of the largest diagonal counts as a failure
constexpr double kMinPivot = 1e-14;
// nystrom jitter on Theta(Z, Z), relative to the mean Gram diagonal: first try and cap
constexpr double kJitterFirst = 1e-10;
constexpr double kJitterMax = 1e-4;
// rows of X per chunk when accumulating Phi^T Phi (bounds the fit's memory at M x kFitChunk)
constexpr Eigen::Index kFitChunk = 2048;
// pivoted selection stops once every residual Theta - Q is below this fraction of the mean
// diagonal (the rest of X lies in the span of the pivots to the jitter's precision)
constexpr double kResidualStop = 1e-10;
// columns per TBB task in the elementwise recursion
constexpr Eigen::Index kColumnsPerTask = 16;

// recursion for one pair: s = Sigma^0(x, y), qa = Sigma^0(x, x), qb = Sigma^0(y, y)
inline double Recurse(double s, double qa, double qb, int depth, double beta2) {
  double theta = s;
  for (int h = 1; h <= depth; ++h) {
    // angle of layer h-1 (cos t = Sigma / sqrt(Sigma_xx Sigma_yy)), clamped against rounding
    const double norm = std::sqrt(qa * qb);
    const double c = norm > 0.0 ? std::clamp(s / norm, -1.0, 1.0) : 0.0;
    const double t = std::acos(c);
    const double sin_t = std::sqrt(std::max(0.0, 1.0 - c * c));
    // arc-cosine step: Sigma^h = (1/pi) n_h (sin t + (pi - t) cos t) + beta^2,
    // dSigma^h = (pi - t) / pi
    s = kInvPi * norm * (sin_t + (kPi - t) * c) + beta2;
    // tangent step: Theta^h = Theta^{h-1} dSigma^h + Sigma^h
    theta = theta * (kPi - t) * kInvPi + s;
    // diagonal of layer h: Sigma^h(x, x) = Sigma^{h-1}(x, x) + beta^2
    qa += beta2;
    qb += beta2;
  }
  return theta;
}

// cholesky in place on the lower triangle of a; zeroes the upper triangle. False when a pivot is
// not positive or falls below kMinPivot times the largest diagonal entry.
bool FactorInPlace(Matrix& a, double* cond_lower_bound) {
  const double max_diag = a.diagonal().maxCoeff();
  Eigen::LLT<Eigen::Ref<Matrix>, Eigen::Lower> llt(a);
  if (llt.info() != Eigen::Success) return false;
  a.triangularView<Eigen::StrictlyUpper>().setZero();
  const Vector pivots = a.diagonal().array().square();
  if (!pivots.allFinite() || !(pivots.minCoeff() > kMinPivot * max_diag)) return false;
  *cond_lower_bound = pivots.maxCoeff() / pivots.minCoeff();
  return true;
}

// packed lower triangle, column by column
void PutLower(ByteWriter& out, const Matrix& l) {
  out.Put<uint64_t>(static_cast<uint64_t>(l.rows()));
  for (Eigen::Index j = 0; j < l.cols(); ++j)
    for (Eigen::Index i = j; i < l.rows(); ++i) out.Put<double>(l(i, j));
}

Matrix GetLower(ByteReader& in, const char* what) {
  const auto n = in.Get<uint64_t>();
  // n (n + 1) / 2 doubles must fit in what is left (checked without overflow)
  if (n > (uint64_t{1} << 31) || n * (n + 1) / 2 > in.remaining() / sizeof(double)) {
    throw FormatError(std::string("ntk model: the stored ") + what + " of order " +
                      std::to_string(n) + " exceeds the " + std::to_string(in.remaining()) +
                      " bytes left");
  }
  Matrix l = Matrix::Zero(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  for (Eigen::Index j = 0; j < l.cols(); ++j)
    for (Eigen::Index i = j; i < l.rows(); ++i) l(i, j) = in.Get<double>();
  if (!l.allFinite() || !(l.diagonal().array() > 0.0).all()) {
    throw FormatError(std::string("ntk model: the stored ") + what +
                      " has a non-finite entry or a non-positive diagonal");
  }
  return l;
}

const char* ModeName(Ntk::Mode mode) {
  switch (mode) {
    case Ntk::Mode::kExact:
      return "exact";
    case Ntk::Mode::kNystrom:
      return "nystrom";
    default:
      return "unfitted";
  }
}

// inducing points the options ask for with N rows (0 = exact)
int64_t InducingFor(int64_t option, int64_t n) {
  if (option > 0) return option;
  return n <= Ntk::kExactMaxRows ? 0 : std::min(Ntk::kAutoInducing, n);
}

void CheckOptions(const NtkOptions& o) {
  EVB_THROW_UNLESS(o.depth >= 1 && o.depth <= Ntk::kMaxDepth,
                   "--depth " << o.depth << " is out of range [1, " << Ntk::kMaxDepth << "]");
  EVB_THROW_UNLESS(std::isfinite(o.lambda) && o.lambda >= 0.0 && o.lambda <= Ntk::kMaxLambda,
                   "--lambda " << o.lambda << " is out of range [0, " << Ntk::kMaxLambda << "]");
  EVB_THROW_UNLESS(o.inducing >= 0 && o.inducing <= Ntk::kMaxInducing,
                   "--inducing " << o.inducing << " is out of range [0, " << Ntk::kMaxInducing
                                 << "] (0 = automatic)");
  EVB_THROW_UNLESS(std::isfinite(o.bias) && o.bias >= 0.0 && o.bias <= Ntk::kMaxBias,
                   "--bias " << o.bias << " is out of range [0, " << Ntk::kMaxBias << "]");
}

const NtkOptions& Checked(const NtkOptions& o) {
  CheckOptions(o);
  return o;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// NtkKernel

NtkKernel::NtkKernel(int depth, double bias) : depth_(depth), bias_(bias) {
  EVB_THROW_UNLESS(depth >= 1, "NTK depth must be >= 1, got " << depth);
  EVB_THROW_UNLESS(std::isfinite(bias) && bias >= 0.0, "NTK bias must be >= 0, got " << bias);
}

Matrix NtkKernel::Cross(RowsRef a, RowsRef b) const {
  EVB_THROW_UNLESS(a.cols() == b.cols(),
                   "NTK rows have " << a.cols() << " and " << b.cols() << " columns");
  const double inv_d = 1.0 / static_cast<double>(a.cols());
  const double beta2 = bias_ * bias_;
  // layer 0: Sigma^0(x, y) = x.y / d + beta^2 (one GEMM) and its diagonals q = |x|^2 / d + beta^2
  Matrix s(a.rows(), b.rows());
  s.noalias() = a * b.transpose();
  const Vector qa = (a.rowwise().squaredNorm() * inv_d).array() + beta2;
  const Vector qb = (b.rowwise().squaredNorm() * inv_d).array() + beta2;
  // layers 1..D: elementwise arc-cosine recursion, columns in parallel
  const int depth = depth_;
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, s.cols(), kColumnsPerTask),
                    [&](const tbb::blocked_range<Eigen::Index>& r) {
                      for (Eigen::Index j = r.begin(); j != r.end(); ++j)
                        for (Eigen::Index i = 0; i < s.rows(); ++i)
                          s(i, j) = Recurse(s(i, j) * inv_d + beta2, qa[i], qb[j], depth, beta2);
                    });
  return s;
}

Vector NtkKernel::Diagonal(RowsRef rows) const {
  const double inv_d = 1.0 / static_cast<double>(rows.cols());
  const double beta2 = bias_ * bias_;
  const double layers = depth_ + 1.0;
  // closed form: Theta(x, x) = (D + 1) q(x) + beta^2 D (D + 1) / 2
  Vector q = (rows.rowwise().squaredNorm() * inv_d).array() + beta2;
  return (q.array() * layers + beta2 * depth_ * layers * 0.5).matrix();
}

Matrix NtkKernel::Gram(RowsRef rows) const {
  const Eigen::Index n = rows.rows();
  const double inv_d = 1.0 / static_cast<double>(rows.cols());
  const double beta2 = bias_ * bias_;
  // layer 0, lower triangle only: Sigma^0 = X X^T / d + beta^2 (one SYRK)
  Matrix s = Matrix::Zero(n, n);
  s.selfadjointView<Eigen::Lower>().rankUpdate(rows, inv_d);
  const Vector q = (rows.rowwise().squaredNorm() * inv_d).array() + beta2;
  const Vector diag = Diagonal(rows);
  // layers 1..D on the strict lower triangle, exact diagonal, mirrored upper triangle
  const int depth = depth_;
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, kColumnsPerTask),
                    [&](const tbb::blocked_range<Eigen::Index>& r) {
                      for (Eigen::Index j = r.begin(); j != r.end(); ++j) {
                        s(j, j) = diag[j];
                        for (Eigen::Index i = j + 1; i < n; ++i)
                          s(i, j) = Recurse(s(i, j) + beta2, q[i], q[j], depth, beta2);
                      }
                    });
  s.triangularView<Eigen::StrictlyUpper>() = s.transpose();
  return s;
}

// ---------------------------------------------------------------------------------------------
// Ntk

Ntk::Ntk(const NtkOptions& options)
    : options_(Checked(options)), kernel_(options_.depth, options_.bias) {}

void Ntk::Fit(const RowMatrix& rows, uint64_t seed) {
  const int64_t n = rows.rows();
  EVB_THROW_UNLESS(n >= 2, "ntk needs at least 2 rows to fit, got " << n);
  EVB_THROW_UNLESS(rows.cols() >= 1, "ntk needs at least 1 column, got " << rows.cols());
  EVB_THROW_UNLESS(rows.allFinite(), "ntk: the fit rows contain a NaN or an infinite value");
  const int64_t m = InducingFor(options_.inducing, n);
  EVB_THROW_UNLESS(m <= n, "--inducing " << m << " exceeds the " << n
                                         << " fit rows; use at most N (or 0 for exact)");
  EVB_THROW_UNLESS(kernel_.Diagonal(rows).maxCoeff() > 0.0,
                   "ntk: every fit row has zero prior variance Theta(x, x) (all-zero rows with "
                   "--bias 0); use --bias > 0");
  // reset, so that a failed fit leaves an unfitted estimator (of the same scoring precision)
  Replace(Ntk(options_));
  if (m == 0) {
    FitExact(rows);
  } else {
    FitNystrom(rows, m, seed);
  }
  dim_ = static_cast<int>(rows.cols());
  rows_ = n;
  seed_ = seed;
  PreparePrecision();
}

void Ntk::FitExact(const RowMatrix& rows) {
  const Eigen::Index n = rows.rows();
  // gram with ridge: Theta(X, X) + r I, r = lambda * mean diagonal
  Matrix gram = kernel_.Gram(rows);
  const double mean_diag = gram.diagonal().mean();
  const double ridge = options_.lambda * mean_diag;
  gram.diagonal().array() += ridge;
  // cholesky: L L^T = Theta(X, X) + r I
  double cond = 0.0;
  EVB_THROW_UNLESS(FactorInPlace(gram, &cond),
                   "ntk: the Gram matrix Theta(X, X) + r I of the "
                       << n << " fit rows is not numerically positive definite (ridge r = " << ridge
                       << " from --lambda " << options_.lambda
                       << "); increase --lambda or remove duplicate rows");
  mode_ = Mode::kExact;
  mean_diag_ = mean_diag;
  ridge_ = ridge;
  cond_gram_ = cond;
  points_ = rows;
  factor_ = std::move(gram);
}

std::vector<Eigen::Index> Ntk::SelectInducing(const RowMatrix& rows, int64_t m, uint64_t seed,
                                              double mean_diag, double* residual_max) const {
  const Eigen::Index n = rows.rows();
  // candidate rows: all of X, or a seeded uniform subset (partial Fisher-Yates on mt19937_64 raw
  // draws, portable across standard libraries) when X is larger than kMaxCandidates
  std::vector<Eigen::Index> pool(static_cast<size_t>(n));
  std::iota(pool.begin(), pool.end(), Eigen::Index{0});
  const Eigen::Index nc = std::min<Eigen::Index>(n, std::max<Eigen::Index>(kMaxCandidates, m));
  if (nc < n) {
    std::mt19937_64 rng(seed);
    for (Eigen::Index i = 0; i < nc; ++i) {
      const auto j = i + static_cast<Eigen::Index>(rng() % static_cast<uint64_t>(n - i));
      std::swap(pool[static_cast<size_t>(i)], pool[static_cast<size_t>(j)]);
    }
    pool.resize(static_cast<size_t>(nc));
    std::sort(pool.begin(), pool.end());
  }
  RowMatrix cand(nc, rows.cols());
  for (Eigen::Index i = 0; i < nc; ++i) cand.row(i) = rows.row(pool[static_cast<size_t>(i)]);

  // greedy pivoted cholesky of Theta(C, C): residual d_i = Theta(c_i, c_i) - Q(c_i, c_i),
  // next pivot p = argmax d (first on ties), g_j = (Theta(C, c_p) - G g_p) / sqrt(d_p)
  Vector resid = kernel_.Diagonal(cand);
  Matrix g(nc, m);
  std::vector<Eigen::Index> picked;
  for (Eigen::Index j = 0; j < m; ++j) {
    Eigen::Index p = 0;
    for (Eigen::Index i = 1; i < nc; ++i)
      if (resid[i] > resid[p]) p = i;
    // the rest of C is already in the span of the pivots (to the jitter's precision)
    if (!(resid[p] > kResidualStop * mean_diag)) break;
    Vector col = kernel_.Cross(cand, cand.row(p)).col(0);
    col.noalias() -= g.leftCols(j) * g.row(p).head(j).transpose();
    col /= std::sqrt(resid[p]);
    g.col(j) = col;
    resid -= col.cwiseAbs2();
    resid[p] = 0.0;
    picked.push_back(pool[static_cast<size_t>(p)]);
  }
  *residual_max = std::max(0.0, resid.maxCoeff());
  std::sort(picked.begin(), picked.end());
  return picked;
}

void Ntk::FitNystrom(const RowMatrix& rows, int64_t m_requested, uint64_t seed) {
  const Eigen::Index n = rows.rows();
  // ridge from the full Gram diagonal: r = lambda * mean_i Theta(x_i, x_i)
  const double mean_diag = kernel_.Diagonal(rows).mean();
  const double ridge = options_.lambda * mean_diag;

  // inducing rows Z: greedy pivoted-Cholesky selection, in row order
  double residual_max = 0.0;
  const std::vector<Eigen::Index> picked =
      SelectInducing(rows, m_requested, seed, mean_diag, &residual_max);
  const auto m = static_cast<Eigen::Index>(picked.size());
  EVB_DEMAND(m >= 1);  // Fit checked max Theta(x, x) > 0, so the first pivot is accepted
  RowMatrix z(m, rows.cols());
  for (Eigen::Index i = 0; i < m; ++i) z.row(i) = rows.row(picked[static_cast<size_t>(i)]);

  // L_Z L_Z^T = Theta(Z, Z) + eps I, eps raised tenfold until the factorisation succeeds
  const Matrix kzz = kernel_.Gram(z);
  Matrix lz;
  double jitter = 0.0, cond_z = 0.0;
  bool ok = false;
  for (double rel = kJitterFirst; rel <= kJitterMax * 1.0000001 && !ok; rel *= 10.0) {
    jitter = rel * mean_diag;
    lz = kzz;
    lz.diagonal().array() += jitter;
    ok = FactorInPlace(lz, &cond_z);
  }
  EVB_THROW_UNLESS(ok, "ntk: Theta(Z, Z) of the " << m << " inducing rows is not positive "
                           << "definite even with jitter " << jitter
                           << "; use fewer --inducing points");

  // A = Phi^T Phi + r I, Phi^T = L_Z^-1 Theta(Z, X), accumulated over row chunks
  Matrix a = Matrix::Zero(m, m);
  for (Eigen::Index begin = 0; begin < n; begin += kFitChunk) {
    const Eigen::Index len = std::min(kFitChunk, n - begin);
    Matrix phi_t = kernel_.Cross(z, rows.middleRows(begin, len));
    lz.triangularView<Eigen::Lower>().solveInPlace(phi_t);
    a.selfadjointView<Eigen::Lower>().rankUpdate(phi_t);
  }
  a.diagonal().array() += ridge;
  // cholesky: L_A L_A^T = A
  double cond_a = 0.0;
  EVB_THROW_UNLESS(FactorInPlace(a, &cond_a),
                   "ntk: Phi^T Phi + r I ("
                       << m << " inducing rows, ridge r = " << ridge << " from --lambda "
                       << options_.lambda
                       << ") is not numerically positive definite; increase --lambda");
  mode_ = Mode::kNystrom;
  mean_diag_ = mean_diag;
  ridge_ = ridge;
  jitter_ = jitter;
  residual_max_ = residual_max;
  cond_gram_ = cond_z;
  cond_a_ = cond_a;
  points_ = std::move(z);
  factor_ = std::move(lz);
  factor_a_ = std::move(a);
}

void Ntk::PreparePrecision() {
  if (precision() != Precision::kFloat32 || mode_ == Mode::kUnfitted) {
    residual_f_ = kernels::TriangularRowNorms();
    posterior_f_ = kernels::TriangularRowNorms();
    return;
  }
  // the triangular inverses in float64, rounded once: |L^-1 k| = ||k^T L^-T||, and in Nystrom
  // mode sqrt(r) |L_A^-1 L_Z^-1 k| = ||k^T (sqrt(r) L_A^-1 L_Z^-1)^T|| (a product of lower
  // triangular matrices is lower triangular)
  Matrix inverse = Matrix::Identity(factor_.rows(), factor_.cols());
  factor_.triangularView<Eigen::Lower>().solveInPlace(inverse);
  residual_f_ = kernels::TriangularRowNorms(inverse.transpose().cast<float>());
  posterior_f_ = kernels::TriangularRowNorms();
  if (mode_ == Mode::kNystrom) {
    factor_a_.triangularView<Eigen::Lower>().solveInPlace(inverse);
    inverse *= std::sqrt(ridge_);
    posterior_f_ = kernels::TriangularRowNorms(inverse.transpose().cast<float>());
  }
}

void Ntk::Replace(Ntk&& other) {
  // the assignment also copies the base's precision (other's default); this one stays
  const Precision kept = precision();
  *this = std::move(other);
  set_precision(kept);
}

void Ntk::ScoreBlockFloat32(RowsRef rows, Eigen::Ref<Vector> omega) const {
  // the prior variance and the cross kernel in float64 as in ScoreBlock; the two quadratic forms
  // as norms of products with the inverse factors, in float32 (PreparePrecision)
  const Eigen::Index n = rows.rows();
  Vector v = kernel_.Diagonal(rows);
  const RowMatrixF k = kernel_.Cross(points_, rows).transpose().cast<float>();
  Vector norms(n);
  residual_f_.Apply(k.data(), n, k.cols(), norms.data());
  v -= norms.cwiseAbs2();
  if (mode_ == Mode::kNystrom) {
    posterior_f_.Apply(k.data(), n, k.cols(), norms.data());
    v += norms.cwiseAbs2();
  }
  omega = v.cwiseMax(0.0).cwiseSqrt();
}

void Ntk::ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const {
  EVB_DEMAND(mode_ != Mode::kUnfitted);
  if (precision() == Precision::kFloat32) {
    ScoreBlockFloat32(rows, omega);
    return;
  }
  // prior variance Theta(x, x) and cross kernel Theta(P, x) (P = X or Z)
  Vector v = kernel_.Diagonal(rows);
  Matrix k = kernel_.Cross(points_, rows);
  // exact: v -= |L^-1 Theta(X, x)|^2 ; nystrom: phi = L_Z^-1 Theta(Z, x), v -= |phi|^2
  factor_.triangularView<Eigen::Lower>().solveInPlace(k);
  v -= k.colwise().squaredNorm().transpose();
  // nystrom: v += r |L_A^-1 phi|^2 (Woodbury form of the Nystrom posterior variance)
  if (mode_ == Mode::kNystrom) {
    factor_a_.triangularView<Eigen::Lower>().solveInPlace(k);
    v += ridge_ * k.colwise().squaredNorm().transpose();
  }
  // Omega = sqrt(max(v, 0))
  omega = v.cwiseMax(0.0).cwiseSqrt();
}

void Ntk::Save(ByteWriter& out) const {
  EVB_THROW_UNLESS(mode_ != Mode::kUnfitted, "ntk: cannot save an unfitted estimator");
  out.Put<uint32_t>(kFormatVersion);
  out.Put<int32_t>(options_.depth);
  out.Put<double>(options_.lambda);
  out.Put<int64_t>(options_.inducing);
  out.Put<double>(options_.bias);
  out.Put<uint8_t>(static_cast<uint8_t>(mode_));
  out.Put<int64_t>(rows_);
  out.Put<uint64_t>(seed_);
  out.Put<double>(mean_diag_);
  out.Put<double>(jitter_);
  out.Put<double>(residual_max_);
  out.Put<double>(cond_gram_);
  out.Put<double>(cond_a_);
  out.PutRowMatrix(points_);
  PutLower(out, factor_);
  if (mode_ == Mode::kNystrom) PutLower(out, factor_a_);
}

void Ntk::Load(ByteReader& in) {
  auto fail = [](const std::string& what) { throw FormatError("ntk model: " + what); };
  const auto version = in.Get<uint32_t>();
  if (version != kFormatVersion) {
    fail("unsupported format version " + std::to_string(version) + " (expected " +
         std::to_string(kFormatVersion) + ")");
  }
  NtkOptions o;
  o.depth = in.Get<int32_t>();
  o.lambda = in.Get<double>();
  o.inducing = in.Get<int64_t>();
  o.bias = in.Get<double>();
  try {
    CheckOptions(o);
  } catch (const InputError& e) {
    fail(std::string("stored options are invalid: ") + e.what());
  }
  Ntk loaded(o);
  const auto mode = in.Get<uint8_t>();
  if (mode != static_cast<uint8_t>(Mode::kExact) && mode != static_cast<uint8_t>(Mode::kNystrom))
    fail("unknown mode " + std::to_string(mode));
  loaded.mode_ = static_cast<Mode>(mode);
  loaded.rows_ = in.Get<int64_t>();
  loaded.seed_ = in.Get<uint64_t>();
  loaded.mean_diag_ = in.Get<double>();
  loaded.jitter_ = in.Get<double>();
  loaded.residual_max_ = in.Get<double>();
  loaded.cond_gram_ = in.Get<double>();
  loaded.cond_a_ = in.Get<double>();
  if (loaded.rows_ < 2) fail("stored row count " + std::to_string(loaded.rows_) + " is below 2");
  if (!(std::isfinite(loaded.mean_diag_) && loaded.mean_diag_ > 0.0) ||
      !(std::isfinite(loaded.jitter_) && loaded.jitter_ >= 0.0) ||
      !(std::isfinite(loaded.residual_max_) && loaded.residual_max_ >= 0.0))
    fail("stored Gram diagonal, jitter or residual is not a finite non-negative number");
  // the one mode and point count the options give for the stored row count
  const int64_t want_m = InducingFor(o.inducing, loaded.rows_);
  if ((want_m == 0) != (loaded.mode_ == Mode::kExact))
    fail(std::string("stored mode ") + ModeName(loaded.mode_) + " contradicts --inducing " +
         std::to_string(o.inducing) + " with " + std::to_string(loaded.rows_) + " rows");
  loaded.points_ = in.GetRowMatrix();
  // exact: all N rows; nystrom: 1..M (the selection may stop early)
  const int64_t want_points = want_m == 0 ? loaded.rows_ : want_m;
  const bool points_ok = want_m == 0
                             ? loaded.points_.rows() == want_points
                             : loaded.points_.rows() >= 1 && loaded.points_.rows() <= want_m;
  if (!points_ok || loaded.points_.cols() < 1 ||
      loaded.points_.cols() > std::numeric_limits<int>::max())
    fail("stored points are " + std::to_string(loaded.points_.rows()) + " x " +
         std::to_string(loaded.points_.cols()) + ", expected " + (want_m == 0 ? "" : "at most ") +
         std::to_string(want_points) + " rows");
  if (!loaded.points_.allFinite()) fail("stored points contain a non-finite value");
  loaded.factor_ = GetLower(in, "Cholesky factor");
  if (loaded.factor_.rows() != loaded.points_.rows())
    fail("stored factor has order " + std::to_string(loaded.factor_.rows()) + " for " +
         std::to_string(loaded.points_.rows()) + " points");
  if (loaded.mode_ == Mode::kNystrom) {
    loaded.factor_a_ = GetLower(in, "factor of Phi^T Phi + r I");
    if (loaded.factor_a_.rows() != loaded.points_.rows())
      fail("stored factor of Phi^T Phi + r I has order " + std::to_string(loaded.factor_a_.rows()) +
           " for " + std::to_string(loaded.points_.rows()) + " points");
  } else if (loaded.jitter_ != 0.0 || loaded.residual_max_ != 0.0) {
    fail("stored jitter or residual is non-zero in exact mode");
  }
  loaded.dim_ = static_cast<int>(loaded.points_.cols());
  loaded.ridge_ = o.lambda * loaded.mean_diag_;
  Replace(std::move(loaded));
}

Description Ntk::Describe() const {
  Description d = {
      {"depth", int64_t{options_.depth}},     {"lambda", options_.lambda},
      {"inducing", options_.inducing},        {"bias", options_.bias},
      {"mode", std::string(ModeName(mode_))},
  };
  if (mode_ == Mode::kUnfitted) return d;
  const auto m = static_cast<int64_t>(points_.rows());
  // bytes of the cached points and dense factors
  const int64_t cache_bytes =
      static_cast<int64_t>(sizeof(double)) * (points_.size() + factor_.size() + factor_a_.size()) +
      static_cast<int64_t>(residual_f_.bytes() + posterior_f_.bytes());
  d.emplace_back("rows", rows_);
  d.emplace_back("dim", int64_t{dim_});
  d.emplace_back("inducing_points", mode_ == Mode::kNystrom ? m : int64_t{0});
  d.emplace_back("seed", static_cast<int64_t>(seed_));
  d.emplace_back("gram_mean_diagonal", mean_diag_);
  d.emplace_back("ridge", ridge_);
  if (mode_ == Mode::kExact) {
    d.emplace_back("gram_condition_lower_bound", cond_gram_);
  } else {
    d.emplace_back("jitter", jitter_);
    d.emplace_back("inducing_residual_max", residual_max_);
    d.emplace_back("kzz_condition_lower_bound", cond_gram_);
    d.emplace_back("a_condition_lower_bound", cond_a_);
  }
  d.emplace_back("cache_bytes", cache_bytes);
  return d;
}

std::unique_ptr<SupportEstimator> Ntk::CloneUnfitted() const {
  return std::make_unique<Ntk>(options_);
}

std::unique_ptr<SupportEstimator> MakeNtk(const EstimatorOptions& options) {
  NtkOptions o;
  o.depth = static_cast<int>(options.GetInt("depth", o.depth, 1, Ntk::kMaxDepth));
  o.lambda = options.GetDouble("lambda", o.lambda, 0.0, Ntk::kMaxLambda);
  o.inducing = options.GetInt("inducing", o.inducing, 0, Ntk::kMaxInducing);
  o.bias = options.GetDouble("bias", o.bias, 0.0, Ntk::kMaxBias);
  return std::make_unique<Ntk>(o);
}

}  // namespace evb
