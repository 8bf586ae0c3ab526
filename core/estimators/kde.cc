#include "core/estimators/kde.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <nanoflann.hpp>
#include <numbers>
#include <sstream>
#include <type_traits>
#include <vector>

#include "core/base/check.h"
#include "core/fast_math.h"
#include "core/registry.h"

namespace evb {

namespace {

constexpr const char* kKind = "kde";
// rows per parallel task when summing at every expert row (fixed, so fits are deterministic)
constexpr Eigen::Index kFitBlockRows = 256;
// reference rows per GEMM chunk of the brute path (keeps the distance block in cache)
constexpr Eigen::Index kBruteChunk = 512;
// exponents below this are clamped (exp(-700) ~ 1e-304 is normal; exp(-709.4) is subnormal)
constexpr double kMinExponent = kFastExpMin;
// nanoflann leaf size (not tuned; nanoflann defaults to 10)
constexpr size_t kLeafSize = 16;

double LogTwoPi() { return std::log(2.0 * std::numbers::pi); }

// r^2 with exp(-r^2 / 2) = tol
double RadiusSquared(double tol) { return 2.0 * std::log(1.0 / tol); }

// out[i] = op(|u - ref_i|^2) over the columns of ref (N x K, column-major): one sweep, K known
// at compile time so the distance stays in registers
template <int K, typename Scalar, typename Op>
void SweepFixed(const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& ref, const Scalar* u, Scalar* out,
                Op op) {
  const Eigen::Index n = ref.rows();
  const Scalar* col[K];
  Scalar x[K];
  for (int j = 0; j < K; ++j) col[j] = ref.col(j).data(), x[j] = u[j];
  for (Eigen::Index i = 0; i < n; ++i) {
    Scalar d2 = 0;
    for (int j = 0; j < K; ++j) {
      const Scalar t = col[j][i] - x[j];
      d2 += t * t;
    }
    out[i] = op(d2);
  }
}

// the same for any K: one sweep per coordinate, then op in place
template <typename Scalar, typename Op>
void SweepAny(const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& ref, const Scalar* u, Scalar* out, Op op) {
  const Eigen::Index n = ref.rows();
  for (Eigen::Index i = 0; i < n; ++i) out[i] = 0;
  for (Eigen::Index j = 0; j < ref.cols(); ++j) {
    const Scalar* rj = ref.col(j).data();
    const Scalar xj = u[j];
    for (Eigen::Index i = 0; i < n; ++i) {
      const Scalar t = rj[i] - xj;
      out[i] += t * t;
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) out[i] = op(out[i]);
}

// calls f with std::integral_constant<int, K> for the K of 1 to 8, where the sweeps have a
// compile-time column count, and with K = 0 (any K) otherwise
template <typename F>
auto WithColumnCount(Eigen::Index k, F&& f) {
  switch (k) {
    case 1:
      return f(std::integral_constant<int, 1>{});
    case 2:
      return f(std::integral_constant<int, 2>{});
    case 3:
      return f(std::integral_constant<int, 3>{});
    case 4:
      return f(std::integral_constant<int, 4>{});
    case 5:
      return f(std::integral_constant<int, 5>{});
    case 6:
      return f(std::integral_constant<int, 6>{});
    case 7:
      return f(std::integral_constant<int, 7>{});
    case 8:
      return f(std::integral_constant<int, 8>{});
    default:
      return f(std::integral_constant<int, 0>{});
  }
}

// op(|u - ref_i|^2) into out, by the sweep for ref's column count
template <typename Scalar, typename Op>
void Sweep(const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& ref, const Scalar* u, Scalar* out, Op op) {
  WithColumnCount(ref.cols(), [&](auto k) {
    if constexpr (decltype(k)::value == 0) {
      SweepAny(ref, u, out, op);
    } else {
      SweepFixed<decltype(k)::value>(ref, u, out, op);
    }
  });
}

// terms[i] = exp(max(c |u - ref_i|^2, kMinExponent))
void BruteTerms(const Matrix& ref, const double* u, double c, double* terms) {
  Sweep(ref, u, terms, [c](double d2) { return FastExp(std::max(c * d2, kMinExponent)); });
}

// log sum_i exp(c d2_i) for c < 0 as log sum_i exp(c (d2_i - m)) + c m, m the smallest d2_i:
// Eigen's vectorised min and sum, the exp in place over d2. d2 must be aligned to
// EIGEN_MAX_ALIGN_BYTES (an Eigen vector's storage): Eigen's reductions start their packets at
// the first aligned element, so the summation order, and the last bits of a row's score, would
// otherwise depend on where the scratch happened to be allocated.
double LogSumOfExpFloat(float* d2, Eigen::Index n, float c) {
  Eigen::Map<Eigen::VectorXf, Eigen::AlignedMax> v(d2, n);
  const float m = v.minCoeff();
  for (Eigen::Index i = 0; i < n; ++i) d2[i] = FastExp(std::max(c * (d2[i] - m), kFastExpMinFloat));
  return std::log(static_cast<double>(v.sum())) + static_cast<double>(c) * static_cast<double>(m);
}

// A float32 kernel sum (kernels::GaussianSums) at least this is taken as it is: its terms lost
// to underflow (below 2^-126, subnormal or 0) are then below 1e-17 of it. A smaller sum (a row
// far from every expert row) is taken again with its largest term factored out.
constexpr double kDirectSumMin = 1e-20;

// float32: log of sum_i exp(c |u - ref_i|^2) over the columns of ref with the largest term
// factored out (LogSumOfExpFloat), for rows far from every reference row. d2: N floats of aligned
// scratch.
double FarLogSumFloat(const Eigen::MatrixXf& ref, const float* u, float c, float* d2) {
  Sweep(ref, u, d2, [](float s) { return s; });
  return LogSumOfExpFloat(d2, ref.rows(), c);
}

std::string FormatList(const Vector& v) {
  std::ostringstream s;
  s.precision(4);
  for (Eigen::Index i = 0; i < v.size(); ++i) s << (i ? " " : "") << v[i];
  return s.str();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// options

std::string KdeMethodName(KdeMethod method) {
  switch (method) {
    case KdeMethod::kAuto:
      return "auto";
    case KdeMethod::kKdTree:
      return "kdtree";
    case KdeMethod::kBrute:
      return "brute";
    case KdeMethod::kExact:
      return "exact";
  }
  return "?";
}

std::string KdeOptions::BandwidthName() const {
  switch (bandwidth) {
    case KdeBandwidth::kScott:
      return "scott";
    case KdeBandwidth::kSilverman:
      return "silverman";
    case KdeBandwidth::kCv:
      return "cv";
    case KdeBandwidth::kFixed: {
      std::ostringstream s;
      s.precision(17);
      s << fixed_bandwidth;
      return s.str();
    }
  }
  return "?";
}

KdeOptions KdeOptions::Parse(const EstimatorOptions& options) {
  KdeOptions out;
  EVB_THROW_UNLESS(!(options.Has("pca") && options.Has("pca-variance")),
                   "--pca and --pca-variance are exclusive: give a component count or a variance "
                   "fraction, not both");
  if (options.Has("pca")) {
    out.pca = static_cast<int>(options.GetInt("pca", 0, 0, 1 << 20));
    out.pca_variance = 0.0;
  }
  if (options.Has("pca-variance")) {
    out.pca_variance = options.GetDouble("pca-variance", 1.0, 0.0, 1.0);
    EVB_THROW_UNLESS(out.pca_variance > 0.0,
                     "--pca-variance must be in (0, 1], got 0 (use --pca 0 for no projection)");
    out.pca = 0;
  }
  out.whiten = options.GetFlag("whiten");

  const std::string bw = options.GetString("bandwidth", out.BandwidthName());
  if (bw == "scott") {
    out.bandwidth = KdeBandwidth::kScott;
  } else if (bw == "silverman") {
    out.bandwidth = KdeBandwidth::kSilverman;
  } else if (bw == "cv") {
    out.bandwidth = KdeBandwidth::kCv;
  } else {
    const char* s = bw.c_str();
    char* end = nullptr;
    errno = 0;
    const double h = std::strtod(s, &end);
    EVB_THROW_UNLESS(end != s && *end == '\0' && errno == 0 && std::isfinite(h) && h > 0.0,
                     "--bandwidth expects scott, silverman, cv or a positive number, got '" << bw << "'");
    out.bandwidth = KdeBandwidth::kFixed;
    out.fixed_bandwidth = h;
  }

  const std::string method =
      options.GetChoice("kde-method", KdeMethodName(out.method), {"auto", "kdtree", "brute", "exact"});
  out.method = method == "kdtree"  ? KdeMethod::kKdTree
               : method == "brute" ? KdeMethod::kBrute
               : method == "exact" ? KdeMethod::kExact
                                   : KdeMethod::kAuto;
  out.tol = options.GetDouble("tol", out.tol, 1e-300, 0.1);
  out.cv_block = static_cast<int>(options.GetInt("cv-block", out.cv_block, 1, 1 << 30));
  return out;
}

// ---------------------------------------------------------------------------------------------
// KD-tree over the scaled rows

struct Kde::Tree {
  // duck-typed nanoflann dataset over a row-major matrix (no copy)
  struct Adaptor {
    const RowMatrix* rows;
    size_t kdtree_get_point_count() const { return static_cast<size_t>(rows->rows()); }
    double kdtree_get_pt(uint32_t i, size_t j) const {
      return (*rows)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
    }
    template <class Box>
    bool kdtree_get_bbox(Box& /*box*/) const {
      return false;
    }
  };
  using Metric = nanoflann::L2_Simple_Adaptor<double, Adaptor, double, uint32_t>;
  using Index = nanoflann::KDTreeSingleIndexAdaptor<Metric, Adaptor, -1, uint32_t>;

  // accumulates exp(-0.5 * inv_m2 * d2) over every point with d2 < radius2 (a per-query object,
  // so concurrent queries share nothing mutable)
  struct KernelSum {
    double radius2;
    double inv_m2;
    uint32_t skip_lo;  // rows [skip_lo, skip_hi) are left out (the query's CV fold)
    uint32_t skip_hi;
    double sum = 0.0;
    size_t count = 0;
    bool full() const { return true; }
    double worstDist() const { return radius2; }
    bool addPoint(double d2, uint32_t index) {
      if (index >= skip_lo && index < skip_hi) return true;
      sum += std::exp(-0.5 * inv_m2 * d2);
      ++count;
      return true;
    }
    size_t size() const { return count; }
  };
  // counts the rows within the radius
  struct Counter {
    double radius2;
    size_t count = 0;
    bool full() const { return true; }
    double worstDist() const { return radius2; }
    bool addPoint(double /*d2*/, uint32_t /*index*/) {
      ++count;
      return true;
    }
    size_t size() const { return count; }
  };

  Adaptor adaptor;
  std::unique_ptr<Index> index;
  int64_t bytes = 0;
};

std::unique_ptr<Kde::Tree> Kde::BuildTree(const RowMatrix& scaled) {
  auto tree = std::make_unique<Tree>();
  tree->adaptor.rows = &scaled;
  tree->index = std::make_unique<Tree::Index>(static_cast<int>(scaled.cols()), tree->adaptor,
                                              nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
  tree->bytes = static_cast<int64_t>(tree->index->usedMemory(*tree->index));
  return tree;
}

// ---------------------------------------------------------------------------------------------
// kernel sums S(u) = (1/N) sum_i exp(-0.5 * inv_m2 * |u - u_i|^2), over the rows outside the
// query's CV fold when pass.fold > 0

namespace {
// [lo, hi): the rows of the fold holding expert row `row` (empty without folds)
std::pair<Eigen::Index, Eigen::Index> FoldOf(const Kde::Pass& pass, Eigen::Index row, Eigen::Index n) {
  if (pass.fold <= 0) return {0, 0};
  const Eigen::Index lo = (row / pass.fold) * pass.fold;
  return {lo, std::min(lo + pass.fold, n)};
}
}  // namespace

void Kde::SumsFor(const RowMatrix& scaled_ref, const Vector& ref_norms, const Tree* tree, RowsRef queries,
                  const Pass& pass, Eigen::Ref<Vector> sums) {
  const Eigen::Index n = scaled_ref.rows();
  const Eigen::Index k = scaled_ref.cols();
  const Eigen::Index b = queries.rows();
  EVB_DEMAND(queries.cols() == k && sums.size() == b && n > 0);
  const double inv_n = 1.0 / static_cast<double>(n);
  switch (pass.method) {
    case KdeMethod::kKdTree: {
      // radius search, kernel terms accumulated in the callback (neglected terms < tol each)
      EVB_DEMAND(tree != nullptr);
      const nanoflann::SearchParams params(32, 0.0f, false);
      for (Eigen::Index q = 0; q < b; ++q) {
        const auto [lo, hi] = FoldOf(pass, pass.offset + q, n);
        Tree::KernelSum acc{pass.radius2, pass.inv_m2, static_cast<uint32_t>(lo), static_cast<uint32_t>(hi)};
        tree->index->findNeighbors(acc, queries.row(q).data(), params);
        sums[q] = acc.sum * inv_n;
      }
      return;
    }
    case KdeMethod::kBrute: {
      if (pass.fold == 0) {
        // every query against every reference row by direct differences, the reference rows
        // innermost (a column-major copy, so each loop is one vectorised sweep over N values),
        // the polynomial exp in place, then Eigen's vectorised sum:
        //   sum_i exp(max(-|u_q - u_i|^2 / (2 m^2), kMinExponent))
        Matrix local;
        if (pass.ref_cols == nullptr) local = scaled_ref;
        const Matrix& ref = pass.ref_cols != nullptr ? *pass.ref_cols : local;
        EVB_DEMAND(ref.rows() == n && ref.cols() == k);
        Vector terms(n);
        const double c = -0.5 * pass.inv_m2;
        for (Eigen::Index q = 0; q < b; ++q) {
          BruteTerms(ref, queries.row(q).data(), c, terms.data());
          sums[q] = terms.sum() * inv_n;
        }
        return;
      }
      // fit-time sums with a fold left out: squared distances |q|^2 + |u_i|^2 - 2 q.u_i by one GEMM per
      // reference chunk, then exp (exponent floored at kMinExponent: no subnormal terms, which are slow and
      // below any tol)
      const Vector qn = queries.rowwise().squaredNorm();
      sums.setZero();
      Matrix d2;
      Eigen::ArrayXXd terms;
      for (Eigen::Index c = 0; c < n; c += kBruteChunk) {
        const Eigen::Index len = std::min(kBruteChunk, n - c);
        d2.noalias() = queries * scaled_ref.middleRows(c, len).transpose();
        d2 = ((-2.0 * d2).colwise() + qn).rowwise() + ref_norms.segment(c, len).transpose();
        terms = (-0.5 * pass.inv_m2 * d2.array().cwiseMax(0.0)).cwiseMax(kMinExponent).exp();
        for (Eigen::Index q = 0; pass.fold > 0 && q < b; ++q) {
          const auto [lo, hi] = FoldOf(pass, pass.offset + q, n);
          const Eigen::Index from = std::max(lo, c), to = std::min(hi, c + len);
          if (from < to) terms.row(q).segment(from - c, to - from).setZero();
        }
        sums += terms.rowwise().sum().matrix();
      }
      sums *= inv_n;
      return;
    }
    case KdeMethod::kExact: {
      // direct differences, every term, in row order
      for (Eigen::Index q = 0; q < b; ++q) {
        const auto [lo, hi] = FoldOf(pass, pass.offset + q, n);
        double acc = 0.0;
        for (Eigen::Index i = 0; i < n; ++i) {
          if (i >= lo && i < hi) continue;
          double d2 = 0.0;
          for (Eigen::Index j = 0; j < k; ++j) {
            const double diff = queries(q, j) - scaled_ref(i, j);
            d2 += diff * diff;
          }
          acc += std::exp(-0.5 * pass.inv_m2 * d2);
        }
        sums[q] = acc * inv_n;
      }
      return;
    }
    case KdeMethod::kAuto:
      break;
  }
  EVB_DEMAND(false && "kde: unresolved kernel-sum method");
}

Vector Kde::SumsAtRows(const RowMatrix& scaled_ref, const Vector& ref_norms, const Tree* tree,
                       const Pass& pass) {
  const Eigen::Index n = scaled_ref.rows();
  Vector sums(n);
  const Matrix cols = scaled_ref;  // the brute path's layout, once for every block
  const Eigen::Index blocks = (n + kFitBlockRows - 1) / kFitBlockRows;
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, blocks, 1),
                    [&](const tbb::blocked_range<Eigen::Index>& r) {
                      for (Eigen::Index blk = r.begin(); blk != r.end(); ++blk) {
                        const Eigen::Index begin = blk * kFitBlockRows;
                        const Eigen::Index len = std::min(kFitBlockRows, n - begin);
                        Pass p = pass;
                        p.offset = begin;
                        p.ref_cols = &cols;
                        SumsFor(scaled_ref, ref_norms, tree, scaled_ref.middleRows(begin, len), p,
                                sums.segment(begin, len));
                      }
                    });
  return sums;
}

double Kde::NeighbourFraction(const RowMatrix& scaled_ref, const Tree& tree, double radius2) {
  // mean share of the rows within the truncation radius, at kFractionSamples evenly spaced rows
  const Eigen::Index n = scaled_ref.rows();
  const Eigen::Index samples = std::min<Eigen::Index>(kFractionSamples, n);
  const nanoflann::SearchParams params(32, 0.0f, false);
  double count = 0.0;
  for (Eigen::Index s = 0; s < samples; ++s) {
    Tree::Counter acc{radius2};
    tree.index->findNeighbors(acc, scaled_ref.row((s * n) / samples).data(), params);
    count += static_cast<double>(acc.count);
  }
  return count / (static_cast<double>(samples) * static_cast<double>(n));
}

// ---------------------------------------------------------------------------------------------
// the estimator

Kde::Kde(KdeOptions options) : options_(options) {}
Kde::~Kde() = default;

std::vector<double> Kde::CvGrid() {
  std::vector<double> grid;
  for (int t = kCvGridMin; t <= kCvGridMax; ++t) grid.push_back(std::exp2(t / 4.0));
  return grid;
}

KdeMethod Kde::Resolve(KdeMethod method, double neighbour_fraction, Eigen::Index k) {
  if (method != KdeMethod::kAuto) return method;
  const double kd = static_cast<double>(k);
  return neighbour_fraction * kd * kd <= kKdTreeMaxWork ? KdeMethod::kKdTree : KdeMethod::kBrute;
}

void Kde::Reset() {
  dim_ = 0;
  center_.resize(0);
  basis_.resize(0, 0);
  whiten_scale_.resize(0);
  component_variance_.resize(0);
  projected_std_.resize(0);
  bandwidth_.resize(0);
  cv_multiplier_ = 1.0;
  cv_scores_.clear();
  scaled_.resize(0, 0);
  scaled_cols_.resize(0, 0);
  scaled_cols_f32_.resize(0, 0);
  ref_sum_ = 0.0;
  ref_row_ = -1;
  method_used_ = KdeMethod::kAuto;
  neighbour_fraction_ = 0.0;
  projection_.resize(0, 0);
  shift_.resize(0);
  norms_.resize(0);
  log_norm_ = 0.0;
  tree_.reset();
}

void Kde::BuildCaches() {
  // u = (x - c) V / (s h) = x P - c P
  const Vector inv = (whiten_scale_.array() * bandwidth_.array()).inverse().matrix();
  projection_ = basis_ * inv.asDiagonal();
  shift_ = projection_.transpose() * center_;
  // log of (2 pi)^(-k/2) / prod_j h_j
  log_norm_ = -0.5 * static_cast<double>(bandwidth_.size()) * LogTwoPi() - bandwidth_.array().log().sum();
}

RowMatrix Kde::ScaledProject(RowsRef rows) const {
  RowMatrix u = rows * projection_;
  u.rowwise() -= shift_.transpose();
  return u;
}

void Kde::Fit(const RowMatrix& rows, uint64_t /*seed: the fit is deterministic*/) {
  const Eigen::Index n = rows.rows();
  const Eigen::Index d = rows.cols();
  EVB_THROW_UNLESS(d >= 1, "kde: the expert rows have no columns");
  EVB_THROW_UNLESS(n >= kMinRows, "kde needs at least " << kMinRows << " expert rows, got " << n);
  EVB_THROW_UNLESS(n < (int64_t{1} << 31), "kde supports at most 2^31 - 1 expert rows, got " << n);
  EVB_THROW_UNLESS(rows.allFinite(), "kde: the expert rows contain NaN or infinite values");
  EVB_THROW_UNLESS(options_.pca <= d, "--pca " << options_.pca << " exceeds the row dimension " << d
                                               << "; give at most " << d << " (or 0 for no projection)");
  EVB_THROW_UNLESS(options_.bandwidth != KdeBandwidth::kCv || options_.cv_block < n,
                   "--cv-block " << options_.cv_block << " leaves no rows outside the fold for " << n
                                 << " expert rows; give at most " << n - 1
                                 << " (a trajectory length; 1 = leave-one-out)");
  Reset();
  const bool project = options_.pca > 0 || options_.pca_variance > 0.0;

  // sample mean and covariance (N - 1)
  const Vector mean = rows.colwise().mean().transpose();
  const RowMatrix centered = rows.rowwise() - mean.transpose();
  const Matrix cov = (centered.transpose() * centered) / static_cast<double>(n - 1);

  Eigen::Index k = d;
  if (project) {
    // principal components by decreasing variance, each oriented with its largest entry positive
    Eigen::SelfAdjointEigenSolver<Matrix> eig(cov);
    EVB_DEMAND(eig.info() == Eigen::Success);
    component_variance_ = eig.eigenvalues().reverse().cwiseMax(0.0);
    Matrix vectors = eig.eigenvectors().rowwise().reverse();
    for (Eigen::Index j = 0; j < d; ++j) {
      Eigen::Index arg = 0;
      vectors.col(j).cwiseAbs().maxCoeff(&arg);
      if (vectors(arg, j) < 0) vectors.col(j) *= -1.0;
    }
    // k: fixed, or the smallest k whose cumulative variance fraction reaches F
    if (options_.pca > 0) {
      k = options_.pca;
    } else {
      const double total = component_variance_.sum();
      EVB_THROW_UNLESS(total > 0.0, "kde: the expert rows have zero variance; nothing to project");
      double cum = 0.0;
      k = d;
      for (Eigen::Index j = 0; j < d; ++j) {
        cum += component_variance_[j];
        if (cum / total >= options_.pca_variance - 1e-12) {
          k = j + 1;
          break;
        }
      }
    }
    center_ = mean;
    basis_ = vectors.leftCols(k);
  } else {
    component_variance_ = cov.diagonal();
    center_ = Vector::Zero(d);
    basis_ = Matrix::Identity(d, d);
  }

  // degenerate components break whitening and sigma-based bandwidths
  const bool needs_sigma = options_.whiten || options_.bandwidth != KdeBandwidth::kFixed;
  if (needs_sigma) {
    const double largest = component_variance_.maxCoeff();
    for (Eigen::Index j = 0; j < k; ++j) {
      const double v = component_variance_[j];
      EVB_THROW_UNLESS(largest > 0.0 && v > kMinVarianceRatio * largest,
                       "kde: " << (project ? "principal component " : "column ") << j
                               << " of the expert rows has (near) zero variance " << v << "; "
                               << (project ? "keep fewer components (--pca or --pca-variance)"
                                           : "project it out with --pca or --pca-variance")
                               << (options_.whiten ? " or drop --whiten" : "")
                               << " or give a fixed --bandwidth");
    }
  }
  whiten_scale_ = options_.whiten ? Vector(component_variance_.head(k).cwiseSqrt()) : Vector(Vector::Ones(k));

  // projected rows z and their sample std (sigma of Scott's and Silverman's rules)
  const RowMatrix z = (centered * basis_) * whiten_scale_.cwiseInverse().asDiagonal();
  projected_std_ = (z.colwise().squaredNorm().transpose() / static_cast<double>(n - 1)).cwiseSqrt();
  const double nd = static_cast<double>(n);
  const double kd = static_cast<double>(k);
  const Vector scott = projected_std_ * std::pow(nd, -1.0 / (kd + 4.0));
  switch (options_.bandwidth) {
    case KdeBandwidth::kFixed:
      bandwidth_ = Vector::Constant(k, options_.fixed_bandwidth);
      break;
    case KdeBandwidth::kScott:
      bandwidth_ = scott;
      break;
    case KdeBandwidth::kSilverman:
      bandwidth_ = projected_std_ * std::pow(4.0 / ((kd + 2.0) * nd), 1.0 / (kd + 4.0));
      break;
    case KdeBandwidth::kCv:
      bandwidth_ = scott;
      break;
  }
  const double radius2 = RadiusSquared(options_.tol);

  const bool wants_tree = options_.method == KdeMethod::kAuto || options_.method == KdeMethod::kKdTree;
  if (options_.bandwidth == KdeBandwidth::kCv) {
    // held-out log-likelihood per multiplier m of Scott's h h0, from the same kernel sums on
    // u0 = z / h0 with the query's fold left out: S_out_i = (N / (N - n_fold)) S_i. Each held-out
    // density is floored at f_floor = tol * C(h0), the same for every m (a floor fixed in kernel
    // sum units would reward small h), i.e. S_out >= tol m^k, and the pass truncates at the
    // radius whose neglected tail is below that floor: exp(-r_m^2 / 2) = min(tol m^k, tol).
    // mean log f = mean log max(S_out, tol m^k) + log C(h0) - k log m
    const Eigen::Index fold = options_.cv_block;
    BuildCaches();
    const RowMatrix u0 = ScaledProject(rows);
    const Vector norms0 = u0.rowwise().squaredNorm();
    const std::unique_ptr<Tree> tree0 = wants_tree ? BuildTree(u0) : nullptr;
    double best = -std::numeric_limits<double>::infinity();
    for (double m : CvGrid()) {
      // (kept above the brute path's exponent clamp, which only binds for tol m^k < e^-700)
      const double log_floor = std::max(std::log(options_.tol) + kd * std::log(m), kMinExponent);
      Pass pass;
      pass.inv_m2 = 1.0 / (m * m);
      pass.radius2 = -2.0 * std::min(log_floor, std::log(options_.tol)) * m * m;
      pass.method =
          Resolve(options_.method, wants_tree ? NeighbourFraction(u0, *tree0, pass.radius2) : 1.0, k);
      pass.fold = fold;
      const Vector s = SumsAtRows(u0, norms0, tree0.get(), pass);
      double loglik = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) {
        const auto [lo, hi] = FoldOf(pass, i, n);
        const double s_out = s[i] * nd / (nd - static_cast<double>(hi - lo));
        loglik += std::max(std::log(s_out), log_floor);
      }
      const double score = loglik / nd + log_norm_ - kd * std::log(m);
      cv_scores_.push_back(score);
      if (score > best) {
        best = score;
        cv_multiplier_ = m;
      }
    }
    bandwidth_ = scott * cv_multiplier_;
  }

  // scaled rows u = z / h, their norms, the tree and the path
  BuildCaches();
  scaled_ = ScaledProject(rows);
  scaled_cols_ = scaled_;
  norms_ = scaled_.rowwise().squaredNorm();
  if (wants_tree) {
    tree_ = BuildTree(scaled_);
    neighbour_fraction_ = NeighbourFraction(scaled_, *tree_, radius2);
  }
  method_used_ = Resolve(options_.method, neighbour_fraction_, k);
  // float32 has only the brute-force kernel: an auto path scores by it in float32 (the KD-tree
  // stays float64's, and --kde-method kdtree's)
  if (precision() == Precision::kFloat32 && options_.method == KdeMethod::kAuto) method_used_ = KdeMethod::kBrute;
  if (method_used_ != KdeMethod::kKdTree) tree_.reset();

  // reference S_ref: the largest kernel sum over the expert rows, by the scoring path
  Pass pass;
  pass.radius2 = radius2;
  pass.method = method_used_;
  const Vector s = SumsAtRows(scaled_, norms_, tree_.get(), pass);
  Eigen::Index arg = 0;
  ref_sum_ = s.maxCoeff(&arg);
  ref_row_ = static_cast<int>(arg);
  EVB_DEMAND(ref_sum_ > 0.0 && std::isfinite(ref_sum_));
  PreparePrecision();  // float32 here always has the brute path (above)
  dim_ = static_cast<int>(d);  // fitted only now: a throw above leaves the estimator unfitted
}

Kde::Pass Kde::ScoringPass(KdeMethod method) const {
  Pass pass;
  pass.radius2 = RadiusSquared(options_.tol);
  pass.method = method == KdeMethod::kAuto ? method_used_ : method;
  pass.ref_cols = &scaled_cols_;
  return pass;
}

void Kde::PreparePrecision() {
  scaled_cols_f32_.resize(0, 0);
  sums_f32_ = kernels::GaussianSums();
  if (precision() != Precision::kFloat32) return;
  EVB_THROW_UNLESS(method_used_ == KdeMethod::kBrute,
                   "kde: float32 scoring runs only on the brute-force path, and this model's path is "
                       << KdeMethodName(method_used_)
                       << "; use --precision float64, or --kde-method brute (docs/estimators.md)");
  scaled_cols_f32_ = scaled_cols_.cast<float>();
  sums_f32_ = kernels::GaussianSums(scaled_);
}

void Kde::ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const {
  // omega = max(0, log S_ref - log max(S, tol))
  const RowMatrix u = ScaledProject(rows);
  if (precision() == Precision::kFloat32) {
    // the projection in float64 (it is a small product), the kernel sums in float32
    // (kernels::GaussianSums), their logs in float64; a row far from every expert row again with
    // its nearest term factored out
    EVB_DEMAND(method_used_ == KdeMethod::kBrute && sums_f32_.rows() == scaled_.rows());
    const Eigen::Index k = u.cols();
    sums_f32_.Apply(u, omega.data());
    std::vector<float> uf(static_cast<size_t>(k));
    Eigen::VectorXf d2;  // aligned storage: LogSumOfExpFloat
    const float c = -0.5f;  // the scoring pass's bandwidth multiplier is 1
    const double log_ref = std::log(ref_sum_), log_tol = std::log(options_.tol);
    const double log_inv_n = -std::log(static_cast<double>(scaled_.rows()));
    for (Eigen::Index q = 0; q < u.rows(); ++q) {
      double log_s = 0.0;
      if (omega[q] >= kDirectSumMin) {
        log_s = std::log(omega[q]) + log_inv_n;
      } else {
        for (Eigen::Index j = 0; j < k; ++j) uf[static_cast<size_t>(j)] = static_cast<float>(u(q, j));
        d2.resize(scaled_cols_f32_.rows());
        log_s = FarLogSumFloat(scaled_cols_f32_, uf.data(), c, d2.data()) + log_inv_n;
      }
      omega[q] = std::max(0.0, log_ref - std::max(log_s, log_tol));
    }
    return;
  }
  SumsFor(scaled_, norms_, tree_.get(), u, ScoringPass(KdeMethod::kAuto), omega);
  const double log_ref = std::log(ref_sum_);
  for (Eigen::Index i = 0; i < omega.size(); ++i) {
    omega[i] = std::max(0.0, log_ref - std::log(std::max(omega[i], options_.tol)));
  }
}

Vector Kde::KernelSums(RowsRef rows, KdeMethod method) const {
  EVB_THROW_UNLESS(dim_ > 0, "kde: KernelSums before Fit or Load");
  EVB_THROW_UNLESS(rows.cols() == dim_,
                   "kde: rows have " << rows.cols() << " columns but the model expects " << dim_);
  const Pass pass = ScoringPass(method);
  EVB_THROW_UNLESS(pass.method != KdeMethod::kKdTree || tree_ != nullptr,
                   "kde: the KD-tree path needs a model whose scoring path is the KD-tree "
                   "(--kde-method kdtree, or auto resolved to it)");
  const RowMatrix u = ScaledProject(rows);
  Vector sums(rows.rows());
  for (Eigen::Index begin = 0; begin < u.rows(); begin += kFitBlockRows) {
    const Eigen::Index len = std::min(kFitBlockRows, u.rows() - begin);
    SumsFor(scaled_, norms_, tree_.get(), u.middleRows(begin, len), pass, sums.segment(begin, len));
  }
  return sums;
}

RowMatrix Kde::Project(RowsRef rows) const {
  EVB_THROW_UNLESS(dim_ > 0, "kde: Project before Fit or Load");
  EVB_THROW_UNLESS(rows.cols() == dim_,
                   "kde: rows have " << rows.cols() << " columns but the model expects " << dim_);
  RowMatrix z = rows * basis_;
  z.rowwise() -= (basis_.transpose() * center_).transpose();
  return z * whiten_scale_.cwiseInverse().asDiagonal();
}

Vector Kde::Density(RowsRef rows) const { return KernelSums(rows, KdeMethod::kAuto) * std::exp(log_norm_); }

Vector Kde::DensityAtProjected(RowsRef z) const {
  EVB_THROW_UNLESS(dim_ > 0, "kde: DensityAtProjected before Fit or Load");
  EVB_THROW_UNLESS(z.cols() == components(), "kde: projected points have " << z.cols()
                                                                           << " columns but the model keeps "
                                                                           << components() << " components");
  const RowMatrix u = z * bandwidth_.cwiseInverse().asDiagonal();
  Vector sums(u.rows());
  const Pass pass = ScoringPass(KdeMethod::kAuto);
  for (Eigen::Index begin = 0; begin < u.rows(); begin += kFitBlockRows) {
    const Eigen::Index len = std::min(kFitBlockRows, u.rows() - begin);
    SumsFor(scaled_, norms_, tree_.get(), u.middleRows(begin, len), pass, sums.segment(begin, len));
  }
  return sums * std::exp(log_norm_);
}

Vector Kde::MarginalDensity(int component, const Vector& t) const {
  EVB_THROW_UNLESS(dim_ > 0, "kde: MarginalDensity before Fit or Load");
  EVB_THROW_UNLESS(component >= 0 && component < components(),
                   "kde: component " << component << " is not in [0, " << components() << ")");
  // 1-D Gaussian KDE of z_j = u_j h_j with bandwidth h_j
  const double h = bandwidth_[component];
  const double c = 1.0 / (static_cast<double>(rows()) * h * std::sqrt(2.0 * std::numbers::pi));
  Vector f(t.size());
  for (Eigen::Index q = 0; q < t.size(); ++q) {
    const double uq = t[q] / h;
    double acc = 0.0;
    for (Eigen::Index i = 0; i < scaled_.rows(); ++i) {
      const double diff = uq - scaled_(i, component);
      acc += std::exp(-0.5 * diff * diff);
    }
    f[q] = c * acc;
  }
  return f;
}

double Kde::explained_variance() const {
  if (dim_ == 0) return 0.0;
  const double total = component_variance_.sum();
  if (options_.pca == 0 && options_.pca_variance == 0.0) return 1.0;
  return total > 0.0 ? component_variance_.head(components()).sum() / total : 0.0;
}

double Kde::log_f_ref() const { return std::log(ref_sum_) + log_norm_; }
double Kde::radius() const { return std::sqrt(RadiusSquared(options_.tol)); }
double Kde::error_bound() const { return method_used_ == KdeMethod::kKdTree ? options_.tol : 0.0; }
double Kde::omega_max() const { return std::max(0.0, std::log(ref_sum_) - std::log(options_.tol)); }

int64_t Kde::cache_bytes() const {
  const auto doubles =
      scaled_.size() + scaled_cols_.size() + norms_.size() + projection_.size() + shift_.size();
  return static_cast<int64_t>(doubles * sizeof(double) + scaled_cols_f32_.size() * sizeof(float) +
                              sums_f32_.bytes()) +
         (tree_ ? tree_->bytes : 0);
}

Description Kde::Describe() const {
  Description d;
  d.emplace_back("kind", std::string(kKind));
  d.emplace_back("pca", int64_t{options_.pca});
  d.emplace_back("pca_variance", options_.pca_variance);
  d.emplace_back("whiten", int64_t{options_.whiten ? 1 : 0});
  d.emplace_back("bandwidth", options_.BandwidthName());
  d.emplace_back("kde_method", KdeMethodName(options_.method));
  d.emplace_back("tol", options_.tol);
  d.emplace_back("cv_block", int64_t{options_.cv_block});
  if (dim_ == 0) {
    d.emplace_back("fitted", int64_t{0});
    return d;
  }
  d.emplace_back("rows", int64_t{rows()});
  d.emplace_back("dim", int64_t{dim_});
  d.emplace_back("components", int64_t{components()});
  d.emplace_back("explained_variance", explained_variance());
  d.emplace_back("h", FormatList(bandwidth_));
  d.emplace_back("h_min", bandwidth_.minCoeff());
  d.emplace_back("h_max", bandwidth_.maxCoeff());
  if (options_.bandwidth == KdeBandwidth::kCv) {
    d.emplace_back("cv_multiplier", cv_multiplier_);
    const bool edge = cv_multiplier_ == CvGrid().front() || cv_multiplier_ == CvGrid().back();
    d.emplace_back("cv_at_grid_edge", int64_t{edge ? 1 : 0});
  }
  d.emplace_back("log_f_ref", log_f_ref());
  d.emplace_back("ref_row", int64_t{ref_row_});
  d.emplace_back("radius", radius());
  d.emplace_back("kernel_sum_error_bound", error_bound());
  d.emplace_back("density_error_bound", error_bound() * std::exp(log_norm_));
  d.emplace_back("omega_max", omega_max());
  d.emplace_back("method", KdeMethodName(method_used_));
  if (options_.method == KdeMethod::kAuto || options_.method == KdeMethod::kKdTree) {
    d.emplace_back("neighbour_fraction", neighbour_fraction_);
  }
  d.emplace_back("cache_bytes", cache_bytes());
  return d;
}

std::unique_ptr<SupportEstimator> Kde::CloneUnfitted() const { return std::make_unique<Kde>(options_); }

// ---------------------------------------------------------------------------------------------
// payload

void Kde::Save(ByteWriter& out) const {
  EVB_THROW_UNLESS(dim_ > 0, "kde: Save before Fit");
  out.Put<uint32_t>(kPayloadVersion);
  out.Put<int32_t>(options_.pca);
  out.Put<double>(options_.pca_variance);
  out.Put<uint8_t>(options_.whiten ? 1 : 0);
  out.Put<int32_t>(static_cast<int32_t>(options_.bandwidth));
  out.Put<double>(options_.fixed_bandwidth);
  out.Put<int32_t>(static_cast<int32_t>(options_.method));
  out.Put<double>(options_.tol);
  out.Put<int32_t>(options_.cv_block);
  out.Put<int32_t>(dim_);
  out.PutVector(center_);
  out.PutMatrix(basis_);
  out.PutVector(whiten_scale_);
  out.PutVector(component_variance_);
  out.PutVector(projected_std_);
  out.PutVector(bandwidth_);
  out.Put<double>(cv_multiplier_);
  out.PutDoubles(cv_scores_);
  out.PutRowMatrix(scaled_);
  out.Put<double>(ref_sum_);
  out.Put<int32_t>(ref_row_);
  out.Put<int32_t>(static_cast<int32_t>(method_used_));
  out.Put<double>(neighbour_fraction_);
}

namespace {
void Expect(bool ok, const std::string& what) {
  if (!ok) throw FormatError("corrupt kde payload: " + what);
}
bool Positive(const Vector& v) { return v.allFinite() && (v.array() > 0.0).all(); }
}  // namespace

void Kde::Load(ByteReader& in) {
  const auto version = in.Get<uint32_t>();
  Expect(version == kPayloadVersion,
         "version " + std::to_string(version) + ", expected " + std::to_string(kPayloadVersion));
  KdeOptions o;
  o.pca = in.Get<int32_t>();
  o.pca_variance = in.Get<double>();
  const auto whiten = in.Get<uint8_t>();
  const auto bandwidth = in.Get<int32_t>();
  o.fixed_bandwidth = in.Get<double>();
  const auto method = in.Get<int32_t>();
  o.tol = in.Get<double>();
  o.cv_block = in.Get<int32_t>();
  Expect(o.pca >= 0, "negative component count");
  Expect(o.pca_variance >= 0.0 && o.pca_variance <= 1.0, "variance fraction outside [0, 1]");
  Expect(whiten <= 1, "whiten flag is not 0 or 1");
  o.whiten = whiten == 1;
  Expect(bandwidth >= 0 && bandwidth <= 3, "unknown bandwidth rule");
  o.bandwidth = static_cast<KdeBandwidth>(bandwidth);
  Expect(std::isfinite(o.fixed_bandwidth) && o.fixed_bandwidth >= 0.0 &&
             (o.bandwidth != KdeBandwidth::kFixed || o.fixed_bandwidth > 0.0),
         "bad fixed bandwidth");
  Expect(method >= 0 && method <= 3, "unknown kernel-sum method");
  o.method = static_cast<KdeMethod>(method);
  Expect(std::isfinite(o.tol) && o.tol >= 1e-300 && o.tol <= 0.1, "tolerance outside [1e-300, 0.1]");
  Expect(o.cv_block >= 1, "CV block below 1");

  const auto d = in.Get<int32_t>();
  Expect(d >= 1, "dimension " + std::to_string(d));
  Vector center = in.GetVector();
  Matrix basis = in.GetMatrix();
  Vector whiten_scale = in.GetVector();
  Vector component_variance = in.GetVector();
  Vector projected_std = in.GetVector();
  Vector bandwidth_v = in.GetVector();
  const double cv_multiplier = in.Get<double>();
  std::vector<double> cv_scores = in.GetDoubles();
  RowMatrix scaled = in.GetRowMatrix();
  const double ref_sum = in.Get<double>();
  const auto ref_row = in.Get<int32_t>();
  const auto method_used = in.Get<int32_t>();
  const double neighbour_fraction = in.Get<double>();

  const Eigen::Index k = basis.cols();
  Expect(center.size() == d && center.allFinite(), "centre size does not match the dimension");
  Expect(basis.rows() == d && k >= 1 && k <= d && basis.allFinite(), "bad projection basis size");
  Expect(whiten_scale.size() == k && Positive(whiten_scale), "bad whitening scales");
  Expect(component_variance.size() == d && component_variance.allFinite(), "bad component variances");
  Expect(projected_std.size() == k && projected_std.allFinite(), "bad projected std");
  Expect(bandwidth_v.size() == k && Positive(bandwidth_v), "bad bandwidths");
  Expect(std::isfinite(cv_multiplier) && cv_multiplier > 0.0, "bad CV multiplier");
  Expect(cv_scores.empty() || cv_scores.size() == CvGrid().size(), "bad CV score count");
  Expect(scaled.rows() >= kMinRows && scaled.cols() == k && scaled.allFinite(),
         "scaled rows do not match the component count");
  Expect(std::isfinite(ref_sum) && ref_sum > 0.0 && ref_sum <= 1.0 + 1e-12,
         "reference kernel sum outside (0, 1]");
  Expect(ref_row >= 0 && ref_row < scaled.rows(), "reference row out of range");
  Expect(method_used >= 1 && method_used <= 3, "unknown resolved method");
  Expect(neighbour_fraction >= 0.0 && neighbour_fraction <= 1.0, "neighbour fraction outside [0, 1]");

  Reset();
  options_ = o;
  dim_ = d;
  center_ = std::move(center);
  basis_ = std::move(basis);
  whiten_scale_ = std::move(whiten_scale);
  component_variance_ = std::move(component_variance);
  projected_std_ = std::move(projected_std);
  bandwidth_ = std::move(bandwidth_v);
  cv_multiplier_ = cv_multiplier;
  cv_scores_ = std::move(cv_scores);
  scaled_ = std::move(scaled);
  ref_sum_ = ref_sum;
  ref_row_ = ref_row;
  method_used_ = static_cast<KdeMethod>(method_used);
  neighbour_fraction_ = neighbour_fraction;

  // rebuild the projection, norms and KD-tree (nanoflann internals are never serialised)
  BuildCaches();
  norms_ = scaled_.rowwise().squaredNorm();
  scaled_cols_ = scaled_;
  if (method_used_ == KdeMethod::kKdTree) tree_ = BuildTree(scaled_);

  // the stored reference sum must be what the stored rows give at the reference row
  Vector check(1);
  SumsFor(scaled_, norms_, tree_.get(), scaled_.middleRows(ref_row_, 1), ScoringPass(KdeMethod::kAuto),
          check);
  if (!(std::abs(check[0] - ref_sum_) <= 1e-9 * ref_sum_)) {
    Reset();
    throw FormatError(
        "corrupt kde payload: the stored reference kernel sum does not match the "
        "stored rows");
  }
  PreparePrecision();
}

std::unique_ptr<SupportEstimator> MakeKde(const EstimatorOptions& options) {
  return std::make_unique<Kde>(KdeOptions::Parse(options));
}

}  // namespace evb
