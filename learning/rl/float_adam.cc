#include "learning/rl/float_adam.h"

#include <cmath>
#include <string>

#include "core/base/check.h"

namespace evb::rl {

namespace {

// "FADM" little-endian: the record tag written by Save
constexpr uint32_t kFloatAdamTag = 0x4d444146;

void PutFloats(ByteWriter& out, const FloatVector& v) {
  out.Put<uint64_t>(static_cast<uint64_t>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) out.Put<float>(v[i]);
}

FloatVector GetFloats(ByteReader& in, const char* what) {
  const uint64_t n = in.Get<uint64_t>();
  if (n > in.remaining() / sizeof(float)) throw FormatError(std::string("truncated: ") + what);
  FloatVector v(static_cast<Eigen::Index>(n));
  for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = in.Get<float>();
  if (!v.allFinite()) throw FormatError(std::string("corrupt: non-finite ") + what);
  return v;
}

}  // namespace

FloatAdam::FloatAdam(Eigen::Index num_params, float learning_rate, float beta1, float beta2, float epsilon)
    : learning_rate_(learning_rate), beta1_(beta1), beta2_(beta2), epsilon_(epsilon) {
  EVB_THROW_UNLESS(std::isfinite(learning_rate) && learning_rate > 0,
                   "Adam learning rate must be positive, got " << learning_rate);
  EVB_THROW_UNLESS(beta1 >= 0 && beta1 < 1 && beta2 >= 0 && beta2 < 1 && epsilon > 0,
                   "Adam needs betas in [0, 1) and a positive epsilon, got " << beta1 << ", " << beta2 << ", "
                                                                             << epsilon);
  m_ = FloatVector::Zero(num_params);
  v_ = FloatVector::Zero(num_params);
}

void FloatAdam::Step(Eigen::Ref<FloatVector> params, const FloatVector& grad) {
  EVB_THROW_UNLESS(params.size() == m_.size() && grad.size() == m_.size(),
                   "Adam over " << m_.size() << " parameters got " << params.size() << " parameters and "
                                << grad.size() << " gradient entries");
  ++steps_;
  m_ = beta1_ * m_ + (1.0f - beta1_) * grad;
  v_ = beta2_ * v_ + (1.0f - beta2_) * grad.cwiseAbs2();
  const double t = static_cast<double>(steps_);
  const float step = static_cast<float>(learning_rate_ * std::sqrt(1.0 - std::pow(beta2_, t)) /
                                        (1.0 - std::pow(beta1_, t)));
  params.array() -= step * m_.array() / (v_.array().sqrt() + epsilon_);
}

void FloatAdam::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kFloatAdamTag);
  out.Put<float>(learning_rate_);
  out.Put<float>(beta1_);
  out.Put<float>(beta2_);
  out.Put<float>(epsilon_);
  out.Put<int64_t>(steps_);
  PutFloats(out, m_);
  PutFloats(out, v_);
}

FloatAdam FloatAdam::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kFloatAdamTag) throw FormatError("corrupt: Adam record tag not found");
  FloatAdam a;
  a.learning_rate_ = in.Get<float>();
  a.beta1_ = in.Get<float>();
  a.beta2_ = in.Get<float>();
  a.epsilon_ = in.Get<float>();
  a.steps_ = in.Get<int64_t>();
  a.m_ = GetFloats(in, "Adam first moment");
  a.v_ = GetFloats(in, "Adam second moment");
  if (a.m_.size() != a.v_.size() || a.steps_ < 0 || !(a.learning_rate_ > 0))
    throw FormatError("corrupt: inconsistent Adam record");
  return a;
}

}  // namespace evb::rl
