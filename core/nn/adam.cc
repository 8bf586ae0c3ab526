#include "core/nn/adam.h"

#include <cmath>
#include <string>

#include "core/base/check.h"

namespace evb::nn {

namespace {
// "ADM1" little-endian: the record tag written by Save
constexpr uint32_t kAdamTag = 0x314d4441;
}  // namespace

void Adam::Validate(const AdamOptions& o) {
  EVB_THROW_UNLESS(std::isfinite(o.learning_rate) && o.learning_rate > 0,
                   "Adam learning rate must be positive, got " << o.learning_rate);
  EVB_THROW_UNLESS(o.beta1 >= 0 && o.beta1 < 1, "Adam beta1 must be in [0, 1), got " << o.beta1);
  EVB_THROW_UNLESS(o.beta2 >= 0 && o.beta2 < 1, "Adam beta2 must be in [0, 1), got " << o.beta2);
  EVB_THROW_UNLESS(std::isfinite(o.epsilon) && o.epsilon > 0,
                   "Adam epsilon must be positive, got " << o.epsilon);
}

Adam::Adam(Eigen::Index num_params, const AdamOptions& options) : options_(options) {
  EVB_THROW_UNLESS(num_params >= 0, "Adam needs a parameter count >= 0, got " << num_params);
  Validate(options_);
  m_ = Vector::Zero(num_params);
  v_ = Vector::Zero(num_params);
}

void Adam::Step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grad) {
  EVB_THROW_UNLESS(params.size() == m_.size() && grad.size() == m_.size(),
                   "Adam was made for " << m_.size() << " parameters, got " << params.size()
                                        << " parameters and " << grad.size() << " gradients");
  ++steps_;
  const double b1 = options_.beta1, b2 = options_.beta2;
  // moments: m = b1 m + (1 - b1) g, v = b2 v + (1 - b2) g^2
  m_ = b1 * m_ + (1.0 - b1) * grad;
  v_.array() = b2 * v_.array() + (1.0 - b2) * grad.array().square();
  // bias-corrected step alpha_t = alpha sqrt(1 - b2^t) / (1 - b1^t)
  const auto t = static_cast<double>(steps_);
  const double alpha_t =
      options_.learning_rate * std::sqrt(1.0 - std::pow(b2, t)) / (1.0 - std::pow(b1, t));
  params.array() -= alpha_t * m_.array() / (v_.array().sqrt() + options_.epsilon);
}

void Adam::Reset() {
  steps_ = 0;
  m_.setZero();
  v_.setZero();
}

void Adam::set_learning_rate(double learning_rate) {
  AdamOptions o = options_;
  o.learning_rate = learning_rate;
  Validate(o);
  options_ = o;
}

void Adam::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kAdamTag);
  out.Put<double>(options_.learning_rate);
  out.Put<double>(options_.beta1);
  out.Put<double>(options_.beta2);
  out.Put<double>(options_.epsilon);
  out.Put<int64_t>(steps_);
  out.Put<uint64_t>(static_cast<uint64_t>(m_.size()));
  for (Eigen::Index i = 0; i < m_.size(); ++i) out.Put<double>(m_[i]);
  for (Eigen::Index i = 0; i < v_.size(); ++i) out.Put<double>(v_[i]);
}

Adam Adam::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kAdamTag) throw FormatError("corrupt: Adam record tag not found");
  AdamOptions o;
  o.learning_rate = in.Get<double>();
  o.beta1 = in.Get<double>();
  o.beta2 = in.Get<double>();
  o.epsilon = in.Get<double>();
  try {
    Validate(o);
  } catch (const InputError& e) {
    throw FormatError(std::string("corrupt: ") + e.what());
  }
  const auto steps = in.Get<int64_t>();
  if (steps < 0) throw FormatError("corrupt: negative Adam step count");
  const auto n = in.Get<uint64_t>();
  if (n > in.remaining() / (2 * sizeof(double)))
    throw FormatError("truncated: Adam moments exceed the bytes left");
  Adam adam(static_cast<Eigen::Index>(n), o);
  adam.steps_ = steps;
  for (uint64_t i = 0; i < n; ++i) adam.m_[static_cast<Eigen::Index>(i)] = in.Get<double>();
  for (uint64_t i = 0; i < n; ++i) adam.v_[static_cast<Eigen::Index>(i)] = in.Get<double>();
  if (!adam.m_.allFinite() || !adam.v_.allFinite() || (adam.v_.array() < 0).any())
    throw FormatError("corrupt: Adam moments are non-finite or negative");
  return adam;
}

}  // namespace evb::nn
