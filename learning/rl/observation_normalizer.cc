#include "learning/rl/observation_normalizer.h"

#include <cmath>
#include <string>

#include "core/base/check.h"

namespace evb::rl {

namespace {
// "NRM1" little-endian: the record tag written by Save
constexpr uint32_t kNormalizerTag = 0x314d524e;
}  // namespace

ObservationNormalizer::ObservationNormalizer(int dim, double clip, double min_variance)
    : clip_(clip), min_variance_(min_variance), mean_(Vector::Zero(dim)), m2_(Vector::Zero(dim)) {
  EVB_THROW_UNLESS(dim >= 1, "observation normaliser dimension must be >= 1, got " << dim);
  EVB_THROW_UNLESS(std::isfinite(clip) && clip > 0, "normaliser clip must be finite and > 0, got " << clip);
  EVB_THROW_UNLESS(std::isfinite(min_variance) && min_variance >= 0,
                   "normaliser variance floor must be finite and >= 0, got " << min_variance);
}

void ObservationNormalizer::Update(RowsRef obs) {
  EVB_THROW_UNLESS(obs.cols() == dim(),
                   "observations have " << obs.cols() << " columns, the normaliser expects " << dim());
  EVB_THROW_UNLESS(obs.allFinite(), "observations passed to the normaliser must be finite");
  if (frozen_ || obs.rows() == 0) return;
  // batch moments, then chan et al.'s merge: delta = mean_b - mean_a,
  // M2 = M2_a + M2_b + delta^2 n_a n_b / n
  const double nb = static_cast<double>(obs.rows());
  const Vector batch_mean = obs.colwise().mean().transpose();
  const Vector batch_m2 = (obs.rowwise() - batch_mean.transpose()).colwise().squaredNorm().transpose();
  const double na = static_cast<double>(count_);
  const double n = na + nb;
  const Vector delta = batch_mean - mean_;
  mean_ += delta * (nb / n);
  m2_ += batch_m2 + delta.cwiseAbs2() * (na * nb / n);
  count_ += obs.rows();
}

Vector ObservationNormalizer::variance() const {
  if (count_ == 0) return Vector::Ones(dim());
  return m2_ / static_cast<double>(count_);
}

Vector ObservationNormalizer::std() const { return variance().cwiseMax(min_variance_).cwiseSqrt(); }

RowMatrix ObservationNormalizer::Apply(RowsRef obs) const {
  EVB_THROW_UNLESS(obs.cols() == dim(),
                   "observations have " << obs.cols() << " columns, the normaliser expects " << dim());
  const Eigen::RowVectorXd inv_std = std().cwiseInverse().transpose();
  RowMatrix z = (obs.rowwise() - mean_.transpose()).array().rowwise() * inv_std.array();
  return z.cwiseMax(-clip_).cwiseMin(clip_);
}

void ObservationNormalizer::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kNormalizerTag);
  out.Put<double>(clip_);
  out.Put<double>(min_variance_);
  out.Put<uint8_t>(frozen_ ? 1 : 0);
  out.Put<int64_t>(count_);
  out.PutVector(mean_);
  out.PutVector(m2_);
}

ObservationNormalizer ObservationNormalizer::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kNormalizerTag) throw FormatError("corrupt: normaliser record tag not found");
  ObservationNormalizer n;
  n.clip_ = in.Get<double>();
  n.min_variance_ = in.Get<double>();
  const uint8_t frozen = in.Get<uint8_t>();
  n.count_ = in.Get<int64_t>();
  n.mean_ = in.GetVector();
  n.m2_ = in.GetVector();
  if (!(std::isfinite(n.clip_) && n.clip_ > 0) || !(std::isfinite(n.min_variance_) && n.min_variance_ >= 0) ||
      frozen > 1 || n.count_ < 0)
    throw FormatError("corrupt: normaliser settings out of range");
  if (n.mean_.size() < 1 || n.m2_.size() != n.mean_.size())
    throw FormatError("corrupt: normaliser mean has " + std::to_string(n.mean_.size()) + " entries and M2 " +
                      std::to_string(n.m2_.size()));
  if (!n.mean_.allFinite() || !n.m2_.allFinite() || (n.m2_.array() < 0).any())
    throw FormatError("corrupt: non-finite or negative normaliser statistics");
  n.frozen_ = frozen == 1;
  return n;
}

bool ObservationNormalizer::operator==(const ObservationNormalizer& other) const {
  return clip_ == other.clip_ && min_variance_ == other.min_variance_ && frozen_ == other.frozen_ &&
         count_ == other.count_ && mean_.size() == other.mean_.size() &&
         (mean_.array() == other.mean_.array()).all() && (m2_.array() == other.m2_.array()).all();
}

}  // namespace evb::rl
