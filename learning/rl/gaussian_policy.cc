#include "learning/rl/gaussian_policy.h"

#include <cmath>
#include <numbers>
#include <string>

#include "core/base/check.h"

namespace evb::rl {

namespace {

// "GPL1" little-endian: the record tag written by Save
constexpr uint32_t kPolicyTag = 0x314c5047;
// 0.5 log(2 pi): the per-dimension normalising constant of a Gaussian
const double kHalfLogTwoPi = 0.5 * std::log(2.0 * std::numbers::pi);

}  // namespace

nn::Mlp MakeHiddenMlp(int in, const std::vector<int>& hidden, int out, nn::Activation activation) {
  std::vector<int> sizes = {in};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(out);
  std::vector<nn::Activation> acts(hidden.size(), activation);
  acts.push_back(nn::Activation::kLinear);
  return nn::Mlp(sizes, acts);
}

GaussianPolicy::GaussianPolicy(int obs_dim, int act_dim, const PolicyOptions& options, uint64_t seed) {
  EVB_THROW_UNLESS(obs_dim >= 1 && act_dim >= 1,
                   "a policy needs obs_dim >= 1 and act_dim >= 1, got " << obs_dim << " and " << act_dim);
  EVB_THROW_UNLESS(std::isfinite(options.init_log_std) && std::isfinite(options.output_scale),
                   "policy init_log_std and output_scale must be finite");
  mean_ = MakeHiddenMlp(obs_dim, options.hidden, act_dim, options.activation);
  mean_.InitializeNormc(seed, 1.0, options.output_scale);
  log_std_ = Vector::Constant(act_dim, options.init_log_std);
}

Vector GaussianPolicy::params() const {
  Vector theta(num_params());
  theta << mean_.params(), log_std_;
  return theta;
}

void GaussianPolicy::SetParams(const Eigen::Ref<const Vector>& params) {
  EVB_THROW_UNLESS(params.size() == num_params(),
                   "policy has " << num_params() << " parameters, got " << params.size());
  EVB_THROW_UNLESS(params.allFinite(), "policy parameters must be finite");
  mean_.SetParams(params.head(mean_.num_params()));
  log_std_ = params.tail(log_std_.size());
}

RowMatrix GaussianPolicy::Mean(RowsRef z) const { return mean_.Forward(z); }

const RowMatrix& GaussianPolicy::Forward(RowsRef z, nn::MlpWorkspace& ws) const {
  return mean_.Forward(z, ws);
}

RowMatrix GaussianPolicy::Sample(RowsRef z, Rng& rng) const {
  RowMatrix a = mean_.Forward(z);
  const Vector sigma = log_std_.array().exp();
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j) a(i, j) += sigma[j] * StandardNormal(rng);
  return a;
}

Vector GaussianPolicy::LogProb(RowsRef z, RowsRef act) const {
  nn::MlpWorkspace ws;
  return LogProb(z, act, ws);
}

Vector GaussianPolicy::LogProb(RowsRef z, RowsRef act, nn::MlpWorkspace& ws) const {
  EVB_THROW_UNLESS(
      act.rows() == z.rows() && act.cols() == act_dim(),
      "actions are " << act.rows() << " x " << act.cols() << ", expected " << z.rows() << " x " << act_dim());
  const RowMatrix& mu = mean_.Forward(z, ws);
  // log pi = -0.5 sum_j u_j^2 - sum_j log sigma_j - d/2 log(2 pi), u = (a - mu) / sigma
  const Eigen::RowVectorXd inv_sigma = (-log_std_).array().exp().transpose();
  const RowMatrix u = (act - mu).array().rowwise() * inv_sigma.array();
  const double constant = log_std_.sum() + kHalfLogTwoPi * static_cast<double>(act_dim());
  return (-0.5 * u.rowwise().squaredNorm()).array() - constant;
}

void GaussianPolicy::LogProbBackward(nn::MlpWorkspace& ws, RowsRef act, const Vector& weights,
                                     Eigen::Ref<Vector> grad) const {
  EVB_THROW_UNLESS(!ws.h.empty() && ws.h.back().rows() == act.rows() && weights.size() == act.rows(),
                   "LogProbBackward needs the forward pass of the same " << act.rows()
                                                                         << " rows and one weight "
                                                                         << "per row");
  EVB_THROW_UNLESS(grad.size() == num_params(),
                   "policy gradient has " << grad.size() << " entries, expected " << num_params());
  const RowMatrix& mu = ws.h.back();
  const Eigen::RowVectorXd inv_var = (-2.0 * log_std_).array().exp().transpose();
  // d log pi / d mu = (a - mu) / sigma^2, d log pi / d log sigma = u^2 - 1
  const RowMatrix diff = act - mu;
  const RowMatrix d_mu = (diff.array().rowwise() * inv_var.array()).colwise() * weights.array();
  mean_.Backward(ws, d_mu, grad.head(mean_.num_params()));
  const RowMatrix u2 = diff.array().square().rowwise() * inv_var.array();
  grad.tail(act_dim()) = ((u2.array() - 1.0).colwise() * weights.array()).colwise().sum().transpose();
}

void GaussianPolicy::FisherVectorProduct(nn::MlpWorkspace& ws, const Eigen::Ref<const Vector>& v,
                                         Eigen::Ref<Vector> out) const {
  EVB_THROW_UNLESS(v.size() == num_params() && out.size() == num_params(),
                   "Fisher-vector product needs vectors of " << num_params() << " entries, got " << v.size()
                                                             << " and " << out.size());
  EVB_THROW_UNLESS(!ws.h.empty() && ws.h.back().rows() > 0, "Fisher-vector product without a forward pass");
  const auto n = static_cast<double>(ws.h.back().rows());
  // mean block: J^T diag(1 / sigma^2) J v / n by one tangent (J v) and one backward (J^T w) pass
  RowMatrix jv;
  mean_.Tangent(ws, v.head(mean_.num_params()), jv);
  const Eigen::RowVectorXd inv_var_n = ((-2.0 * log_std_).array().exp() / n).transpose();
  jv.array().rowwise() *= inv_var_n.array();
  mean_.Backward(ws, jv, out.head(mean_.num_params()));
  // log-std block: d^2 KL / d log sigma_j^2 = 2 at sigma = sigma_old, no cross terms with the mean
  out.tail(act_dim()) = 2.0 * v.tail(act_dim());
}

double GaussianPolicy::Entropy() const {
  return log_std_.sum() + (kHalfLogTwoPi + 0.5) * static_cast<double>(act_dim());
}

Vector GaussianPolicy::Kl(RowsRef mean_p, const Vector& log_std_p, RowsRef mean_q, const Vector& log_std_q) {
  EVB_THROW_UNLESS(mean_p.rows() == mean_q.rows() && mean_p.cols() == mean_q.cols() &&
                       log_std_p.size() == mean_p.cols() && log_std_q.size() == mean_p.cols(),
                   "KL needs means of the same shape and one log-std per column");
  // KL(p || q) = sum_j log(sq/sp) + (sp^2 + (mp - mq)^2) / (2 sq^2) - 1/2
  const Eigen::RowVectorXd inv_var_q = (-2.0 * log_std_q).array().exp().transpose();
  const Eigen::RowVectorXd var_p = (2.0 * log_std_p).array().exp().transpose();
  const double log_ratio = (log_std_q - log_std_p).sum();
  const double spread =
      0.5 * (var_p.array() * inv_var_q.array()).sum() - 0.5 * static_cast<double>(mean_p.cols());
  const RowMatrix d2 = (mean_p - mean_q).array().square().rowwise() * inv_var_q.array();
  return (0.5 * d2.rowwise().sum()).array() + (log_ratio + spread);
}

double GaussianPolicy::MeanKl(const GaussianPolicy& other, RowsRef z) const {
  EVB_THROW_UNLESS(other.act_dim() == act_dim() && other.obs_dim() == obs_dim(),
                   "KL between policies of different shapes");
  return Kl(Mean(z), log_std_, other.Mean(z), other.log_std_).mean();
}

void GaussianPolicy::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kPolicyTag);
  mean_.Save(out);
  out.PutVector(log_std_);
}

GaussianPolicy GaussianPolicy::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kPolicyTag) throw FormatError("corrupt: policy record tag not found");
  GaussianPolicy p;
  p.mean_ = nn::Mlp::Load(in);
  p.log_std_ = in.GetVector();
  if (p.log_std_.size() != p.mean_.output_dim())
    throw FormatError("corrupt: policy has " + std::to_string(p.log_std_.size()) + " log-stds for " +
                      std::to_string(p.mean_.output_dim()) + " action dimensions");
  if (!p.log_std_.allFinite()) throw FormatError("corrupt: non-finite policy log-std");
  return p;
}

bool GaussianPolicy::operator==(const GaussianPolicy& other) const {
  return mean_ == other.mean_ && log_std_.size() == other.log_std_.size() &&
         (log_std_.array() == other.log_std_.array()).all();
}

}  // namespace evb::rl
