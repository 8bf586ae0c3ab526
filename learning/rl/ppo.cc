#include "learning/rl/ppo.h"

#include <algorithm>
#include <cmath>

#include "core/base/check.h"
#include "learning/rl/value_function.h"

namespace evb::rl {

namespace {
// "PPO1" little-endian: the state record tag
constexpr uint32_t kPpoTag = 0x314f5050;
}  // namespace

PolicyOptions PpoPolicyOptions() {
  PolicyOptions o;
  o.hidden = {64, 64};
  return o;
}

ValueOptions PpoValueOptions() {
  ValueOptions o;
  o.hidden = {64, 64};
  return o;
}

double PpoLoss(const GaussianPolicy& policy, const nn::Mlp& value_net, const PpoMinibatch& mb,
               const PpoOptions& options, Vector* grad, double* clip_fraction) {
  const Eigen::Index n = mb.z.rows();
  EVB_THROW_UNLESS(n > 0 && mb.act.rows() == n && mb.advantages.size() == n && mb.returns.size() == n &&
                       mb.old_values.size() == n && mb.old_log_prob.size() == n,
                   "PPO minibatch parts disagree in length");
  const double inv_n = 1.0 / static_cast<double>(n);
  const double eps = options.clip;

  // clipped policy objective: the pessimistic of the plain and the clipped ratio term
  nn::MlpWorkspace pws;
  const Vector ratio = (policy.LogProb(mb.z, mb.act, pws) - mb.old_log_prob).array().exp();
  Vector d_logp(n);  // dL / d log pi_i
  double policy_loss = 0.0;
  Eigen::Index clipped = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double a = mb.advantages[i];
    const double plain = -a * ratio[i];
    const double bounded = -a * std::clamp(ratio[i], 1.0 - eps, 1.0 + eps);
    policy_loss += std::max(plain, bounded);
    // the plain term carries the gradient when it is the larger one; the clipped one is constant
    d_logp[i] = plain >= bounded ? plain * inv_n : 0.0;
    if (std::abs(ratio[i] - 1.0) > eps) ++clipped;
  }
  policy_loss *= inv_n;

  // value loss, clipped around the old prediction
  nn::MlpWorkspace vws;
  const Vector v = value_net.Forward(mb.z, vws).col(0);
  Vector d_v(n);  // dL / dV_i
  double value_loss = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double plain = v[i] - mb.returns[i];
    double term = plain * plain;
    double slope = plain;
    if (options.clip_value_loss) {
      const double v_clip = mb.old_values[i] + std::clamp(v[i] - mb.old_values[i], -eps, eps);
      const double bounded = v_clip - mb.returns[i];
      if (bounded * bounded > term) {
        term = bounded * bounded;
        slope = 0.0;  // outside the clip band V_clip does not depend on V
      }
    }
    value_loss += 0.5 * term * inv_n;
    d_v[i] = options.value_coef * slope * inv_n;
  }

  if (grad != nullptr) {
    // [policy gradient (with the entropy bonus on log sigma), value gradient]
    grad->resize(policy.num_params() + value_net.num_params());
    policy.LogProbBackward(pws, mb.act, d_logp, grad->head(policy.num_params()));
    grad->segment(policy.num_params() - policy.act_dim(), policy.act_dim()).array() -= options.entropy_coef;
    const RowMatrix d_out = d_v;
    value_net.Backward(vws, d_out, grad->tail(value_net.num_params()));
  }
  if (clip_fraction != nullptr) *clip_fraction = static_cast<double>(clipped) * inv_n;
  return policy_loss - options.entropy_coef * policy.Entropy() + options.value_coef * value_loss;
}

PpoUpdater::PpoUpdater(const PpoOptions& options) : options_(options) {
  EVB_THROW_UNLESS(options.steps_per_batch >= 1 && options.epochs >= 1 && options.minibatch >= 1,
                   "PPO needs steps_per_batch, epochs and minibatch >= 1, got "
                       << options.steps_per_batch << ", " << options.epochs << " and " << options.minibatch);
  EVB_THROW_UNLESS(options.clip > 0 && options.clip < 1, "PPO clip must lie in (0, 1), got " << options.clip);
  EVB_THROW_UNLESS(options.learning_rate > 0 && std::isfinite(options.learning_rate),
                   "PPO learning_rate must be > 0, got " << options.learning_rate);
  EVB_THROW_UNLESS(options.anneal_updates >= 0,
                   "PPO anneal_updates must be >= 0, got " << options.anneal_updates);
  EVB_THROW_UNLESS(options.target_kl >= 0, "PPO target_kl must be >= 0 (0: off), got " << options.target_kl);
}

RolloutSettings PpoUpdater::rollout_settings() const {
  return {options_.steps_per_batch, options_.gamma, options_.lambda};
}

UpdateStats PpoUpdater::Update(Agent& agent, const UpdateBatch& batch, Rng& rng) {
  GaussianPolicy& pi = agent.policy;
  nn::Mlp& vnet = agent.value.mutable_net();
  const Eigen::Index np = pi.num_params();
  const Eigen::Index n = batch.z.rows();
  Vector theta(np + vnet.num_params());
  theta << pi.params(), vnet.params();
  if (!adam_ || adam_->num_params() != theta.size()) {
    nn::AdamOptions ao;
    ao.learning_rate = options_.learning_rate;
    ao.epsilon = 1e-5;  // baselines ppo2's Adam epsilon
    adam_.emplace(theta.size(), ao);
  }
  // linear learning-rate annealing (ppo2's lr * (1 - done / total), held at its last value after)
  if (options_.anneal_updates > 0) {
    const double total = options_.anneal_updates;
    const double frac = std::max(1.0 - static_cast<double>(updates_) / total, 1.0 / total);
    adam_->set_learning_rate(options_.learning_rate * frac);
  }

  const RowMatrix old_mean = pi.Mean(batch.z);
  const Vector old_log_std = pi.log_std();
  PpoMinibatch full{batch.z,       batch.act,        Standardize(batch.advantages),
                    batch.returns, batch.old_values, batch.old_log_prob};
  const double loss_before = PpoLoss(pi, vnet, full, options_);

  // epochs of shuffled minibatches, one joint adam step each
  const auto rows = static_cast<size_t>(n);
  const size_t mb = std::min(rows, static_cast<size_t>(options_.minibatch));
  Vector grad;
  double last_clip_fraction = 0.0;
  for (int epoch = 0; epoch < options_.epochs; ++epoch) {
    const std::vector<Eigen::Index> order = RandomPermutation(n, rng);
    double clip_sum = 0.0;
    Eigen::Index clip_rows = 0;
    for (size_t begin = 0; begin < rows; begin += mb) {
      const size_t end = std::min(rows, begin + mb);
      PpoMinibatch m{GatherRows(batch.z, order, begin, end),
                     GatherRows(batch.act, order, begin, end),
                     Standardize(GatherEntries(batch.advantages, order, begin, end)),
                     GatherEntries(batch.returns, order, begin, end),
                     GatherEntries(batch.old_values, order, begin, end),
                     GatherEntries(batch.old_log_prob, order, begin, end)};
      double clip_fraction = 0.0;
      PpoLoss(pi, vnet, m, options_, &grad, &clip_fraction);
      clip_sum += clip_fraction * static_cast<double>(end - begin);
      clip_rows += static_cast<Eigen::Index>(end - begin);
      // global norm clip, then the step on [theta_pi, theta_V]
      const double norm = grad.norm();
      if (options_.max_grad_norm > 0 && norm > options_.max_grad_norm) grad *= options_.max_grad_norm / norm;
      adam_->Step(theta, grad);
      pi.SetParams(theta.head(np));
      vnet.SetParams(theta.tail(vnet.num_params()));
    }
    last_clip_fraction = clip_sum / static_cast<double>(clip_rows);
    // early stop once the policy is target_kl away from the one that collected the batch
    if (options_.target_kl > 0 &&
        GaussianPolicy::Kl(old_mean, old_log_std, pi.Mean(batch.z), pi.log_std()).mean() > options_.target_kl)
      break;
  }

  UpdateStats stats;
  stats.kl = GaussianPolicy::Kl(old_mean, old_log_std, pi.Mean(batch.z), pi.log_std()).mean();
  stats.entropy = pi.Entropy();
  stats.value_loss = agent.value.MeanSquaredError(batch.z, batch.returns);
  stats.surrogate_gain = loss_before - PpoLoss(pi, vnet, full, options_);
  stats.clip_fraction = last_clip_fraction;
  ++updates_;
  return stats;
}

void PpoUpdater::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kPpoTag);
  out.Put<int64_t>(updates_);
  out.Put<uint8_t>(adam_ ? 1 : 0);
  if (adam_) adam_->Save(out);
}

void PpoUpdater::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kPpoTag) throw FormatError("corrupt: PPO state record tag not found");
  const auto updates = in.Get<int64_t>();
  const auto has_adam = in.Get<uint8_t>();
  if (updates < 0 || has_adam > 1) throw FormatError("corrupt: PPO state out of range");
  updates_ = updates;
  adam_.reset();
  if (has_adam == 1) adam_.emplace(nn::Adam::Load(in));
}

}  // namespace evb::rl
