#include "core/estimators/sieve.h"

#include <cmath>
#include <random>

#include "core/base/check.h"
#include "core/base/random.h"
#include "core/registry.h"
#include "core/student_t.h"

namespace evb {

namespace {
constexpr double kPaperScale = 5.0;  // the paper code's multiplier in place of the t quantile
// columns of the triangular factor's product taken at a time (Sieve::ScoreBlock)
constexpr Eigen::Index kFactorBlock = 64;

// z = xi U for U (p x p) upper triangular, in column blocks of kFactorBlock: the columns [j, j + w)
// of z need only the first j + w columns of xi (Sieve::ScoreBlock says why)
template <typename Xi, typename Upper, typename Z>
void UpperTriangularProduct(const Xi& xi, const Upper& upper, Z& z) {
  const Eigen::Index p = xi.cols();
  for (Eigen::Index j = 0; j < p; j += kFactorBlock) {
    const Eigen::Index w = std::min<Eigen::Index>(kFactorBlock, p - j);
    z.middleCols(j, w).noalias() = xi.leftCols(j + w) * upper.block(0, j, j + w, w);
  }
}
}  // namespace

std::unique_ptr<SupportEstimator> MakeSieve(const EstimatorOptions& options) {
  SieveOptions o;
  o.basis = ParseSieveBasis(options.GetString("basis", SieveBasisName(o.basis)));
  o.features = static_cast<int>(options.GetInt("features", o.features, 1, 100000));
  o.lambda = options.GetDouble("lambda", o.lambda, 0.0, 1e12);
  o.lengthscale = options.GetDouble("lengthscale", o.lengthscale, 0.0, 1e12);
  o.alpha = options.GetDouble("alpha", o.alpha, 1e-12, 0.999999);
  return std::make_unique<Sieve>(o);
}

void Sieve::Fit(const RowMatrix& rows, uint64_t seed) {
  const Eigen::Index n = rows.rows();
  EVB_THROW_UNLESS(n >= 2 && rows.cols() >= 1, "evb needs at least 2 rows and 1 column, got "
                                                   << n << " x " << rows.cols());
  basis_ = SieveBasis::Fit(options_.basis, rows, options_.features, options_.lengthscale, seed);
  const int p = basis_.output_dim();
  EVB_THROW_UNLESS(n > p, "evb with basis " << SieveBasisName(options_.basis) << " has p = " << p
                                            << " features but only N = " << n
                                            << " rows; N - p must be positive (use fewer --features)");
  RowMatrix xi;
  basis_.Apply(rows, &xi);

  // Gram matrix G = sum_i xi_i xi_i^T + lambda I
  Matrix gram = Matrix::Zero(p, p);
  gram.selfadjointView<Eigen::Lower>().rankUpdate(xi.transpose());
  gram.diagonal().array() += options_.lambda;
  gram.triangularView<Eigen::StrictlyUpper>() = gram.transpose();
  Eigen::LLT<Matrix> llt(gram);
  const Vector diag = llt.matrixL().toDenseMatrix().diagonal();
  // a pivot ratio below 1e-7 (condition above 1e14) means G is singular to working precision
  EVB_THROW_UNLESS(llt.info() == Eigen::Success && diag.allFinite() && diag.minCoeff() > 1e-7 * diag.maxCoeff(),
                   "evb Gram matrix of basis " << SieveBasisName(options_.basis)
                                               << " is singular or not positive definite; use --lambda > 0 "
                                                  "(now " << options_.lambda << ") or a smaller basis");
  condition_ = std::pow(diag.maxCoeff() / diag.minCoeff(), 2.0);

  // eq. 7: synthetic responses R = xi theta0 + eps, theta0 ~ N(0, I), eps ~ N(0, 1)
  std::mt19937_64 rng(seed ^ 0x5851f42d4c957f2dull);
  Vector theta0(p);
  for (int j = 0; j < p; ++j) theta0[j] = StandardNormal(rng);
  Vector response = xi * theta0;
  for (Eigen::Index i = 0; i < n; ++i) response[i] += StandardNormal(rng);
  // least squares theta_hat = G^-1 xi^T R, sigma_hat^2 = RSS / (N - p)
  const Vector theta_hat = llt.solve(xi.transpose() * response);
  const double rss = (response - xi * theta_hat).squaredNorm();
  sigma_hat_ = std::sqrt(rss / static_cast<double>(n - p));

  // eq. 9: Omega = c ||L^-1 xi||, c = t_{alpha/2, N-p} sigma_hat (5 sigma_hat for paper-linear)
  if (options_.basis == SieveBasisKind::kPaperLinear) {
    t_quantile_ = 0.0;
    scale_ = kPaperScale * sigma_hat_;
  } else {
    t_quantile_ = StudentTQuantile(1.0 - options_.alpha / 2.0, static_cast<double>(n - p));
    scale_ = t_quantile_ * sigma_hat_;
  }
  Matrix inv_factor = Matrix::Identity(p, p);
  llt.matrixL().solveInPlace(inv_factor);
  scaled_inverse_factor_ = scale_ * inv_factor;
  scaled_inverse_factor_.triangularView<Eigen::StrictlyUpper>().setZero();
  rows_ = n;
  PreparePrecision();
}

void Sieve::PreparePrecision() {
  if (precision() == Precision::kFloat32) {
    basis_.PrepareFloat32();
    factor_f_ = kernels::TriangularRowNorms(scaled_inverse_factor_.transpose().cast<float>());
  } else {
    factor_f_ = kernels::TriangularRowNorms();
  }
}

void Sieve::ScoreBlock(RowsRef rows, Eigen::Ref<Vector> omega) const {
  if (precision() == Precision::kFloat32) {
    ScoreBlockFloat32(rows, omega);
    return;
  }
  RowMatrix xi;
  basis_.Apply(rows, &xi);
  // z = xi A^T, Omega = ||z|| per row. A is lower triangular, so A^T is upper: the columns
  // [j, j + w) of z need only the first j + w features. Column blocks of kFactorBlock skip the
  // zero part (62% of the dense multiply-adds at p = 256), each a dense product of a shape fixed
  // by p (not by the rows), so a row's score stays the same bits whatever rows share its block
  RowMatrix z(xi.rows(), xi.cols());
  UpperTriangularProduct(xi, scaled_inverse_factor_.transpose(), z);
  omega = z.rowwise().norm();
}

void Sieve::ScoreBlockFloat32(RowsRef rows, Eigen::Ref<Vector> omega) const {
  // the basis expansion and ||xi A^T|| in row-stable float32 kernels (no tile padding: Sieve::
  // score_tile_rows), the factor packed once by PreparePrecision
  const RowMatrixF x = rows.cast<float>();
  RowMatrixF xi;
  basis_.ApplyFloat32(x, &xi);
  EVB_DEMAND(omega.innerStride() == 1);
  factor_f_.Apply(xi.data(), xi.rows(), xi.cols(), omega.data());
}

void Sieve::Save(ByteWriter& out) const {
  out.Put<int32_t>(static_cast<int32_t>(options_.basis));
  out.Put<int32_t>(options_.features);
  out.Put<double>(options_.lambda);
  out.Put<double>(options_.lengthscale);
  out.Put<double>(options_.alpha);
  basis_.Save(out);
  out.Put<int64_t>(rows_);
  out.Put<double>(sigma_hat_);
  out.Put<double>(t_quantile_);
  out.Put<double>(scale_);
  out.Put<double>(condition_);
  out.PutMatrix(scaled_inverse_factor_);
}

void Sieve::Load(ByteReader& in) {
  const auto basis = in.Get<int32_t>();
  if (basis < 0 || basis > static_cast<int32_t>(SieveBasisKind::kPaperLinear))
    throw FormatError("corrupt: unknown sieve basis code " + std::to_string(basis));
  options_.basis = static_cast<SieveBasisKind>(basis);
  options_.features = in.Get<int32_t>();
  options_.lambda = in.Get<double>();
  options_.lengthscale = in.Get<double>();
  options_.alpha = in.Get<double>();
  basis_ = SieveBasis::Load(in);
  rows_ = in.Get<int64_t>();
  sigma_hat_ = in.Get<double>();
  t_quantile_ = in.Get<double>();
  scale_ = in.Get<double>();
  condition_ = in.Get<double>();
  scaled_inverse_factor_ = in.GetMatrix();
  if (basis_.kind() != options_.basis) throw FormatError("corrupt: sieve basis kind disagrees with options");
  const int p = basis_.output_dim();
  if (scaled_inverse_factor_.rows() != p || scaled_inverse_factor_.cols() != p)
    throw FormatError("corrupt: sieve factor is " + std::to_string(scaled_inverse_factor_.rows()) + " x " +
                      std::to_string(scaled_inverse_factor_.cols()) + ", expected " + std::to_string(p) +
                      " x " + std::to_string(p));
  if (!scaled_inverse_factor_.allFinite() || !(sigma_hat_ >= 0) || !std::isfinite(scale_))
    throw FormatError("corrupt: sieve parameters are not finite");
  PreparePrecision();
}

Description Sieve::Describe() const {
  Description d;
  d.emplace_back("basis", SieveBasisName(options_.basis));
  if (options_.basis == SieveBasisKind::kRff || options_.basis == SieveBasisKind::kRelu)
    d.emplace_back("features", static_cast<int64_t>(options_.features));
  if (options_.basis == SieveBasisKind::kRff) d.emplace_back("lengthscale", basis_.lengthscale());
  d.emplace_back("p", static_cast<int64_t>(basis_.output_dim()));
  d.emplace_back("lambda", options_.lambda);
  d.emplace_back("alpha", options_.alpha);
  d.emplace_back("fit_rows", rows_);
  d.emplace_back("sigma_hat", sigma_hat_);
  d.emplace_back("t_quantile", t_quantile_);
  d.emplace_back("gram_condition", condition_);
  d.emplace_back("cache_bytes", static_cast<int64_t>(scaled_inverse_factor_.size() * sizeof(double) +
                                                     factor_f_.bytes()));
  return d;
}

std::unique_ptr<SupportEstimator> Sieve::CloneUnfitted() const { return std::make_unique<Sieve>(options_); }

}  // namespace evb
