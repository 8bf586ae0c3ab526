#include "learning/rl/squashed_gaussian_policy.h"

#include <cmath>
#include <numbers>

#include "core/base/check.h"

namespace evb::rl {

namespace {

constexpr float kHalfLogTwoPi = 0.91893853320467274f;  // 0.5 log(2 pi)
constexpr float kLogTwo = std::numbers::ln2_v<float>;
constexpr float kHalfRange = 0.5f * (SquashedGaussianPolicy::kLogStdMax - SquashedGaussianPolicy::kLogStdMin);
// the first actions: mean near 0, log-std near the middle of its range
constexpr float kOutputScale = 0.01f;

// softplus(x) = log(1 + e^x) without overflow
inline float Softplus(float x) { return x > 0 ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x)); }

}  // namespace

SquashedGaussianPolicy::SquashedGaussianPolicy(int obs_dim, int act_dim, const std::vector<int>& hidden,
                                               uint64_t seed) {
  EVB_THROW_UNLESS(obs_dim >= 1 && act_dim >= 1,
                   "a policy needs positive widths, got obs " << obs_dim << " and act " << act_dim);
  std::vector<int> sizes{obs_dim};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(2 * act_dim);
  net_ = FloatMlp(sizes);
  net_.Initialize(seed, kOutputScale);
}

void SquashedGaussianPolicy::Sample(const Eigen::Ref<const FloatRows>& obs, const FloatRows& eps,
                                    FloatMlpWorkspace& ws, SquashedSample* out) const {
  const int d = act_dim();
  EVB_THROW_UNLESS(eps.rows() == obs.rows() && eps.cols() == d,
                   "policy noise is " << eps.rows() << " x " << eps.cols() << ", expected " << obs.rows()
                                      << " x " << d);
  const FloatRows& raw = net_.Forward(obs, ws);
  const Eigen::Index n = obs.rows();
  out->eps = eps;
  // log sigma = lo + (hi - lo)(tanh(r) + 1)/2
  out->log_std = (kLogStdMin + kHalfRange * (raw.rightCols(d).array().tanh() + 1.0f)).matrix();
  out->pre_tanh = (raw.leftCols(d).array() + out->log_std.array().exp() * eps.array()).matrix();
  out->action = out->pre_tanh.array().tanh().matrix();
  out->log_prob.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    float lp = 0;
    for (int j = 0; j < d; ++j) {
      // log N(u; mu, sigma) with (u - mu)/sigma = eps, minus log(1 - tanh(u)^2)
      const float u = out->pre_tanh(i, j);
      lp += -0.5f * eps(i, j) * eps(i, j) - out->log_std(i, j) - kHalfLogTwoPi -
            2.0f * (kLogTwo - u - Softplus(-2.0f * u));
    }
    out->log_prob[i] = lp;
  }
}

FloatRows SquashedGaussianPolicy::MeanAction(const Eigen::Ref<const FloatRows>& obs) const {
  FloatMlpWorkspace ws;
  return net_.Forward(obs, ws).leftCols(act_dim()).array().tanh().matrix();
}

void SquashedGaussianPolicy::Backward(FloatMlpWorkspace& ws, const SquashedSample& sample,
                                      const FloatRows& d_action, const FloatVector& d_log_prob,
                                      FloatVector* grad) const {
  const int d = act_dim();
  const Eigen::Index n = sample.action.rows();
  EVB_THROW_UNLESS(d_action.rows() == n && d_action.cols() == d && d_log_prob.size() == n,
                   "policy backward: gradients of " << d_action.rows() << " x " << d_action.cols() << " and "
                                                    << d_log_prob.size() << " for a sample of " << n << " x "
                                                    << d);
  EVB_THROW_UNLESS(!ws.h.empty() && ws.h.back().rows() == n, "policy backward without its forward pass");
  const FloatRows& raw = ws.h.back();
  FloatRows d_raw(n, 2 * d);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) {
      const float a = sample.action(i, j);
      const float sigma = std::exp(sample.log_std(i, j));
      // d log pi / du = 2 tanh(u) (from -log(1 - tanh^2 u)); da/du = 1 - a^2
      const float du = d_action(i, j) * (1.0f - a * a) + d_log_prob[i] * 2.0f * a;
      // u = mu + sigma eps: du/dmu = 1, du/dlog sigma = sigma eps; log pi has -log sigma directly
      const float dlog_std = du * sigma * sample.eps(i, j) - d_log_prob[i];
      const float t = std::tanh(raw(i, d + j));
      d_raw(i, j) = du;
      d_raw(i, d + j) = dlog_std * kHalfRange * (1.0f - t * t);
    }
  }
  net_.Backward(ws, d_raw, grad, nullptr);
}

void SquashedGaussianPolicy::Save(ByteWriter& out) const { net_.Save(out); }

SquashedGaussianPolicy SquashedGaussianPolicy::Load(ByteReader& in) {
  SquashedGaussianPolicy p;
  p.net_ = FloatMlp::Load(in);
  if (p.net_.output_dim() % 2 != 0) throw FormatError("corrupt: policy network has an odd output width");
  return p;
}

}  // namespace evb::rl
