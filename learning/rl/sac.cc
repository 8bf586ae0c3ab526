#include "learning/rl/sac.h"

#include <algorithm>
#include <string>

#include "core/base/check.h"

namespace evb::rl {

namespace {

// "SAC1" little-endian: the record tag written by Save
constexpr uint32_t kSacTag = 0x31434153;

FloatMlp MakeCritic(int obs_dim, int act_dim, const std::vector<int>& hidden, uint64_t seed) {
  std::vector<int> sizes{obs_dim + act_dim};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(1);
  FloatMlp q(sizes);
  q.Initialize(seed);
  return q;
}

void Validate(const SacOptions& o) {
  EVB_THROW_UNLESS(!o.hidden.empty(), "SAC needs at least one hidden layer");
  EVB_THROW_UNLESS(o.batch_size >= 1 && o.batch_size <= (1 << 16),
                   "SAC batch size must be in [1, 65536], got " << o.batch_size);
  EVB_THROW_UNLESS(o.gamma >= 0 && o.gamma < 1, "SAC gamma must be in [0, 1), got " << o.gamma);
  EVB_THROW_UNLESS(o.polyak >= 0 && o.polyak <= 1, "SAC polyak rate must be in [0, 1], got " << o.polyak);
  EVB_THROW_UNLESS(o.initial_alpha > 0 && std::isfinite(o.initial_alpha),
                   "SAC initial alpha must be positive, got " << o.initial_alpha);
  EVB_THROW_UNLESS(std::isfinite(o.reward_scale) && std::isfinite(o.absorbing_reward),
                   "SAC reward scale and absorbing reward must be finite");
  EVB_THROW_UNLESS(std::isnan(o.target_entropy) || std::isfinite(o.target_entropy),
                   "SAC target entropy must be finite (or NaN for -act_dim)");
}

void PutOptions(ByteWriter& out, const SacOptions& o) {
  out.Put<uint32_t>(static_cast<uint32_t>(o.hidden.size()));
  for (int h : o.hidden) out.Put<int32_t>(h);
  out.Put<int32_t>(o.batch_size);
  for (float f : {o.gamma, o.polyak, o.actor_lr, o.critic_lr, o.alpha_lr, o.initial_alpha, o.target_entropy,
                  o.reward_scale, o.absorbing_reward})
    out.Put<float>(f);
}

SacOptions GetOptions(ByteReader& in) {
  SacOptions o;
  const uint32_t layers = in.Get<uint32_t>();
  if (layers < 1 || layers > 64) throw FormatError("corrupt: SAC hidden layer count");
  o.hidden.resize(layers);
  for (int& h : o.hidden) h = in.Get<int32_t>();
  o.batch_size = in.Get<int32_t>();
  for (float* f : {&o.gamma, &o.polyak, &o.actor_lr, &o.critic_lr, &o.alpha_lr, &o.initial_alpha,
                   &o.target_entropy, &o.reward_scale, &o.absorbing_reward})
    *f = in.Get<float>();
  return o;
}

}  // namespace

void ConcatColumns(const FloatRows& obs, const FloatRows& act, FloatRows* out) {
  EVB_THROW_UNLESS(obs.rows() == act.rows(),
                   obs.rows() << " observation rows but " << act.rows() << " action rows");
  out->resize(obs.rows(), obs.cols() + act.cols());
  out->leftCols(obs.cols()) = obs;
  out->rightCols(act.cols()) = act;
}

Sac::Sac(int obs_dim, int act_dim, const SacOptions& options, uint64_t seed) : options_(options) {
  Validate(options_);
  target_entropy_ = std::isnan(options_.target_entropy) ? -static_cast<float>(act_dim) : options_.target_entropy;
  actor_ = SquashedGaussianPolicy(obs_dim, act_dim, options_.hidden, seed);
  for (int k = 0; k < 2; ++k) {
    q_[k] = MakeCritic(obs_dim, act_dim, options_.hidden, seed + 1 + k);
    q_target_[k] = q_[k];
    q_adam_[k] = FloatAdam(q_[k].num_params(), options_.critic_lr);
  }
  actor_adam_ = FloatAdam(actor_.net().num_params(), options_.actor_lr);
  log_alpha_ = FloatVector::Constant(1, std::log(options_.initial_alpha));
  alpha_adam_ = FloatAdam(1, options_.alpha_lr);
}

FloatRows Sac::StandardNormalRows(Eigen::Index rows, Rng& rng) const {
  FloatRows eps(rows, act_dim());
  for (Eigen::Index i = 0; i < rows; ++i)
    for (int j = 0; j < act_dim(); ++j) eps(i, j) = static_cast<float>(StandardNormal(rng));
  return eps;
}

FloatRows Sac::Act(const FloatRows& obs, Rng& rng) const {
  const FloatRows eps = StandardNormalRows(obs.rows(), rng);
  FloatMlpWorkspace ws;
  SquashedSample s;
  actor_.Sample(obs, eps, ws, &s);
  return s.action;
}

FloatVector Sac::Targets(const ReplayBatch& batch, const FloatRows& next_eps) const {
  const Eigen::Index n = batch.obs.rows();
  EVB_THROW_UNLESS(batch.next_obs.rows() == n && batch.reward.size() == n && batch.terminal.size() == n,
                   "a replay batch with inconsistent row counts");
  // a' ~ pi(. | s'), soft value min_k Q'_k(s', a') - alpha log pi(a' | s')
  actor_.Sample(batch.next_obs, next_eps, actor_ws_, &sample_);
  ConcatColumns(batch.next_obs, sample_.action, &qin_);
  const FloatRows& q1 = q_target_[0].Forward(qin_, target_ws_[0]);
  const FloatRows& q2 = q_target_[1].Forward(qin_, target_ws_[1]);
  const float alpha = std::exp(log_alpha_[0]);
  const float c = options_.reward_scale, gamma = options_.gamma;
  const float absorbing_value = c * options_.absorbing_reward / (1.0f - gamma);
  FloatVector y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const float soft = std::min(q1(i, 0), q2(i, 0)) - alpha * sample_.log_prob[i];
    // a true termination leads to the absorbing state; a truncation bootstraps from s'
    const float next = batch.terminal[i] > 0.5f ? absorbing_value : soft;
    y[i] = c * batch.reward[i] + gamma * next;
  }
  return y;
}

SacUpdateStats Sac::Update(const ReplayBuffer& buffer, Rng& rng) {
  buffer.Sample(options_.batch_size, rng, &batch_);
  return Update(batch_, rng);
}

SacUpdateStats Sac::Update(const ReplayBatch& batch, Rng& rng) {
  const Eigen::Index n = batch.obs.rows();
  EVB_THROW_UNLESS(n >= 1 && batch.obs.cols() == obs_dim() && batch.act.cols() == act_dim() &&
                       batch.act.rows() == n,
                   "a replay batch of " << batch.obs.cols() << " + " << batch.act.cols() << " columns for SAC on "
                                        << obs_dim() << " + " << act_dim());
  SacUpdateStats stats;
  const float alpha = std::exp(log_alpha_[0]);
  stats.alpha = alpha;
  const float inv_n = 1.0f / static_cast<float>(n);

  // critics: 0.5 mean (Q_k(s, a) - y)^2
  const FloatVector y = Targets(batch, StandardNormalRows(n, rng));
  ConcatColumns(batch.obs, batch.act, &qin_);
  for (int k = 0; k < 2; ++k) {
    const FloatRows& q = q_[k].Forward(qin_, q_ws_[k]);
    dq_ = (q.col(0) - y) * inv_n;
    stats.critic_loss += 0.5f * (q.col(0) - y).squaredNorm() * inv_n;
    if (k == 0) stats.q_mean = q.mean();
    q_[k].Backward(q_ws_[k], dq_, &grad_, nullptr);
    q_adam_[k].Step(q_[k].mutable_params(), grad_);
  }
  stats.critic_loss *= 0.5f;

  // actor: mean(alpha log pi(a~ | s) - min_k Q_k(s, a~)) through the updated critics
  actor_.Sample(batch.obs, StandardNormalRows(n, rng), actor_ws_, &sample_);
  ConcatColumns(batch.obs, sample_.action, &qin_);
  const FloatRows& q1 = q_[0].Forward(qin_, q_ws_[0]);
  const FloatRows& q2 = q_[1].Forward(qin_, q_ws_[1]);
  FloatRows d1 = FloatRows::Zero(n, 1), d2 = FloatRows::Zero(n, 1);
  float min_sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    // the gradient of min flows into the smaller critic only
    if (q1(i, 0) <= q2(i, 0)) {
      d1(i, 0) = -inv_n;
      min_sum += q1(i, 0);
    } else {
      d2(i, 0) = -inv_n;
      min_sum += q2(i, 0);
    }
  }
  q_[0].Backward(q_ws_[0], d1, nullptr, &d_in_[0]);
  q_[1].Backward(q_ws_[1], d2, nullptr, &d_in_[1]);
  const FloatRows d_action = d_in_[0].rightCols(act_dim()) + d_in_[1].rightCols(act_dim());
  const FloatVector d_log_prob = FloatVector::Constant(n, alpha * inv_n);
  const float mean_log_prob = sample_.log_prob.mean();
  stats.actor_loss = alpha * mean_log_prob - min_sum * inv_n;
  stats.entropy = -mean_log_prob;
  actor_.Backward(actor_ws_, sample_, d_action, d_log_prob, &grad_);
  actor_adam_.Step(actor_.mutable_net().mutable_params(), grad_);

  // temperature: d/dlog_alpha of -log_alpha mean(log pi + target_entropy)
  const FloatVector alpha_grad = FloatVector::Constant(1, -(mean_log_prob + target_entropy_));
  alpha_adam_.Step(log_alpha_, alpha_grad);

  // target critics follow slowly
  for (int k = 0; k < 2; ++k) PolyakAverage(q_[k].params(), options_.polyak, q_target_[k].mutable_params());
  ++updates_;
  return stats;
}

void Sac::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kSacTag);
  PutOptions(out, options_);
  out.Put<float>(target_entropy_);
  actor_.Save(out);
  for (int k = 0; k < 2; ++k) {
    q_[k].Save(out);
    q_target_[k].Save(out);
    q_adam_[k].Save(out);
  }
  actor_adam_.Save(out);
  alpha_adam_.Save(out);
  out.Put<float>(log_alpha_[0]);
  out.Put<int64_t>(updates_);
}

Sac Sac::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kSacTag) throw FormatError("corrupt: SAC record tag not found");
  Sac s;
  s.options_ = GetOptions(in);
  s.target_entropy_ = in.Get<float>();
  s.actor_ = SquashedGaussianPolicy::Load(in);
  for (int k = 0; k < 2; ++k) {
    s.q_[k] = FloatMlp::Load(in);
    s.q_target_[k] = FloatMlp::Load(in);
    s.q_adam_[k] = FloatAdam::Load(in);
  }
  s.actor_adam_ = FloatAdam::Load(in);
  s.alpha_adam_ = FloatAdam::Load(in);
  s.log_alpha_ = FloatVector::Constant(1, in.Get<float>());
  s.updates_ = in.Get<int64_t>();
  const int in_dim = s.actor_.obs_dim() + s.actor_.act_dim();
  for (int k = 0; k < 2; ++k)
    if (s.q_[k].input_dim() != in_dim || s.q_target_[k].input_dim() != in_dim || s.q_[k].output_dim() != 1)
      throw FormatError("corrupt: SAC critic widths do not match the actor");
  if (!std::isfinite(s.log_alpha_[0])) throw FormatError("corrupt: SAC temperature");
  return s;
}

}  // namespace evb::rl
