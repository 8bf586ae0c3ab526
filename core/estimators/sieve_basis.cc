#include "core/estimators/sieve_basis.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "core/base/check.h"
#include "core/base/random.h"
#include "core/fast_math.h"

namespace evb {

SieveBasisKind ParseSieveBasis(const std::string& name) {
  if (name == "linear") return SieveBasisKind::kLinear;
  if (name == "poly2") return SieveBasisKind::kPoly2;
  if (name == "rff") return SieveBasisKind::kRff;
  if (name == "relu") return SieveBasisKind::kRelu;
  if (name == "paper-linear") return SieveBasisKind::kPaperLinear;
  throw InputError("--basis " + name + " is not one of: linear poly2 rff relu paper-linear");
}

std::string SieveBasisName(SieveBasisKind kind) {
  switch (kind) {
    case SieveBasisKind::kLinear:
      return "linear";
    case SieveBasisKind::kPoly2:
      return "poly2";
    case SieveBasisKind::kRff:
      return "rff";
    case SieveBasisKind::kRelu:
      return "relu";
    case SieveBasisKind::kPaperLinear:
      return "paper-linear";
  }
  return "?";
}

double MedianPairwiseDistance(RowsRef rows, int max_rows, uint64_t seed) {
  const Eigen::Index n = rows.rows();
  EVB_THROW_UNLESS(n >= 2, "median heuristic needs at least 2 rows");
  std::vector<Eigen::Index> idx(n);
  for (Eigen::Index i = 0; i < n; ++i) idx[i] = i;
  if (n > max_rows) {
    Rng rng(seed);
    idx = RandomPermutation(n, rng);
    idx.resize(max_rows);
  }
  std::vector<double> d;
  d.reserve(idx.size() * (idx.size() - 1) / 2);
  for (size_t i = 0; i < idx.size(); ++i)
    for (size_t j = i + 1; j < idx.size(); ++j) d.push_back((rows.row(idx[i]) - rows.row(idx[j])).norm());
  auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

SieveBasis SieveBasis::Fit(SieveBasisKind kind, RowsRef rows, int features, double lengthscale,
                           uint64_t seed) {
  const int d = static_cast<int>(rows.cols());
  EVB_THROW_UNLESS(d > 0, "sieve basis needs at least one input column");
  SieveBasis b;
  b.kind_ = kind;
  b.input_dim_ = d;
  std::mt19937_64 rng(seed);
  switch (kind) {
    case SieveBasisKind::kLinear:
      b.output_dim_ = d + 1;
      break;
    case SieveBasisKind::kPoly2:
      b.output_dim_ = 1 + d + d * (d + 1) / 2;
      break;
    case SieveBasisKind::kPaperLinear:
      b.output_dim_ = d;
      break;
    case SieveBasisKind::kRff:
    case SieveBasisKind::kRelu: {
      EVB_THROW_UNLESS(features >= 1,
                       "--features must be >= 1 for basis " << SieveBasisName(kind) << ", got " << features);
      b.output_dim_ = features + 1;
      b.weights_t_.resize(d, features);
      b.offsets_.resize(features);
      if (kind == SieveBasisKind::kRff) {
        // rff: W ~ N(0, 1/l^2) with l from the median heuristic, b ~ U[0, 2pi)
        b.lengthscale_ =
            lengthscale > 0 ? lengthscale : MedianPairwiseDistance(rows, 1000, seed ^ 0x9e3779b97f4a7c15ull);
        EVB_THROW_UNLESS(b.lengthscale_ > 0, "rff length scale is 0: the rows are all equal");
        for (Eigen::Index i = 0; i < b.weights_t_.size(); ++i)
          b.weights_t_.data()[i] = StandardNormal(rng) / b.lengthscale_;
        for (int j = 0; j < features; ++j) b.offsets_[j] = Uniform(rng, 0.0, 2.0 * std::numbers::pi);
      } else {
        // relu: He-scaled weights so W x is O(1) on standardised rows
        const double s = std::sqrt(2.0 / d);
        for (Eigen::Index i = 0; i < b.weights_t_.size(); ++i) b.weights_t_.data()[i] = s * StandardNormal(rng);
        for (int j = 0; j < features; ++j) b.offsets_[j] = StandardNormal(rng);
      }
      break;
    }
  }
  return b;
}

namespace {
// The basis expansion in the scalar type of the kernels that use it: float64 rows with the fitted
// weights, or float32 rows with their float32 copies (SieveBasis::PrepareFloat32). One body for
// both, so the two precisions compute the same features in the same order; only the random
// features' projection differs: project(x, args) writes x W + b into args (n x F), an Eigen GEMM
// in float64 (padded to its tiles by the caller, core/estimator.h) and the row-stable
// kernels::RowProjection in float32.
template <typename Scalar, typename Project>
void ApplyBasis(SieveBasisKind kind, int d,
                const Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>& x,
                Eigen::Index features, const Project& project,
                Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& xi) {
  const Eigen::Index n = x.rows();
  switch (kind) {
    case SieveBasisKind::kPaperLinear:
      xi = x;
      return;
    case SieveBasisKind::kLinear:
      xi.col(0).setOnes();
      xi.rightCols(d) = x;
      return;
    case SieveBasisKind::kPoly2: {
      xi.col(0).setOnes();
      xi.middleCols(1, d) = x;
      int c = 1 + d;
      for (int i = 0; i < d; ++i)
        for (int j = i; j < d; ++j) xi.col(c++) = x.col(i).cwiseProduct(x.col(j));
      return;
    }
    case SieveBasisKind::kRff: {
      xi.col(0).setOnes();
      auto args = xi.rightCols(features);
      project(x, args);
      const auto s = static_cast<Scalar>(std::sqrt(2.0 / static_cast<double>(features)));
      // cos(projection + offset) in one vectorised sweep per row (FastCos; Eigen's double cos is
      // a scalar call per element), std::cos for the rare arguments beyond FastCos's range
      const Scalar limit = FastCosMaxArg<Scalar>();
      const bool beyond = (args.array().abs() > limit).any() || !args.allFinite();
      Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> again;
      if (beyond) again = args;  // the arguments, for the rows that need std::cos
      for (Eigen::Index r = 0; r < n; ++r) {
        Scalar* a = args.row(r).data();
        for (Eigen::Index f = 0; f < features; ++f) a[f] = FastCos(a[f]) * s;
      }
      if (beyond) {  // those rows again with std::cos (which gives NaN for inf, as before)
        for (Eigen::Index r = 0; r < n; ++r)
          if ((again.row(r).array().abs() > limit).any() || !again.row(r).allFinite())
            args.row(r) = again.row(r).array().cos() * s;
      }
      return;
    }
    case SieveBasisKind::kRelu: {
      xi.col(0).setOnes();
      auto args = xi.rightCols(features);
      project(x, args);
      const auto s = static_cast<Scalar>(1.0 / std::sqrt(static_cast<double>(features)));
      args = (args.array().max(Scalar(0)) * s).matrix();
      return;
    }
  }
}
}  // namespace

void SieveBasis::Apply(RowsRef x, RowMatrix* out) const {
  EVB_THROW_UNLESS(x.cols() == input_dim_, "basis expects " << input_dim_ << " columns, got " << x.cols());
  out->resize(x.rows(), output_dim_);
  ApplyBasis<double>(kind_, input_dim_, x, offsets_.size(),
                     [this](RowsRef rows, auto& args) {
                       args.noalias() = rows * weights_t_;
                       args.rowwise() += offsets_;
                     },
                     *out);
}

void SieveBasis::PrepareFloat32() {
  if (kind_ == SieveBasisKind::kRff || kind_ == SieveBasisKind::kRelu)
    projection_f_ = kernels::RowProjection(weights_t_.cast<float>(), offsets_.cast<float>());
  prepared_f_ = true;
}

void SieveBasis::ApplyFloat32(const Eigen::Ref<const RowMatrixF>& x, RowMatrixF* out) const {
  EVB_THROW_UNLESS(x.cols() == input_dim_, "basis expects " << input_dim_ << " columns, got " << x.cols());
  EVB_DEMAND(prepared_f_);  // PrepareFloat32 was called
  out->resize(x.rows(), output_dim_);
  ApplyBasis<float>(kind_, input_dim_, x, offsets_.size(),
                    [this](const Eigen::Ref<const RowMatrixF>& rows, auto& args) {
                      // the kernel writes whole registers: into a padded scratch, then the F columns
                      RowMatrixF padded(rows.rows(), projection_f_.padded_output_dim());
                      projection_f_.Apply(rows.data(), rows.rows(), rows.outerStride(), padded.data(), padded.cols());
                      args = padded.leftCols(args.cols());
                    },
                    *out);
}

void SieveBasis::Save(ByteWriter& out) const {
  out.Put<int32_t>(static_cast<int32_t>(kind_));
  out.Put<int32_t>(input_dim_);
  out.Put<int32_t>(output_dim_);
  out.Put<double>(lengthscale_);
  out.PutRowMatrix(weights_t_);
  out.PutVector(offsets_.transpose());
}

SieveBasis SieveBasis::Load(ByteReader& in) {
  SieveBasis b;
  const auto kind = in.Get<int32_t>();
  if (kind < 0 || kind > static_cast<int32_t>(SieveBasisKind::kPaperLinear))
    throw FormatError("corrupt: unknown sieve basis code " + std::to_string(kind));
  b.kind_ = static_cast<SieveBasisKind>(kind);
  b.input_dim_ = in.Get<int32_t>();
  b.output_dim_ = in.Get<int32_t>();
  b.lengthscale_ = in.Get<double>();
  b.weights_t_ = in.GetRowMatrix();
  b.offsets_ = in.GetVector().transpose();
  const int d = b.input_dim_;
  if (d <= 0 || d > 100000) throw FormatError("corrupt: sieve basis input dimension " + std::to_string(d));
  int expected = 0;
  switch (b.kind_) {
    case SieveBasisKind::kLinear:
      expected = d + 1;
      break;
    case SieveBasisKind::kPoly2:
      expected = 1 + d + d * (d + 1) / 2;
      break;
    case SieveBasisKind::kPaperLinear:
      expected = d;
      break;
    case SieveBasisKind::kRff:
    case SieveBasisKind::kRelu:
      expected = static_cast<int>(b.offsets_.size()) + 1;
      if (b.weights_t_.rows() != d || b.weights_t_.cols() != b.offsets_.size() || b.offsets_.size() == 0)
        throw FormatError("corrupt: random sieve basis weights have inconsistent shapes");
      break;
  }
  if (b.output_dim_ != expected)
    throw FormatError("corrupt: sieve basis output dimension " + std::to_string(b.output_dim_) +
                      ", expected " + std::to_string(expected));
  return b;
}

}  // namespace evb
