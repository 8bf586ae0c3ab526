#include "learning/rl/trpo.h"

#include <cmath>

#include "core/base/check.h"

namespace evb::rl {

namespace {
// "TRP1" little-endian: the state record tag
constexpr uint32_t kTrpoTag = 0x31505254;
}  // namespace

Vector ConjugateGradient(const std::function<void(const Vector& p, Vector& ap)>& apply, const Vector& b,
                         int iterations, double residual_tol) {
  Vector x = Vector::Zero(b.size());
  Vector r = b;
  Vector p = b;
  Vector ap(b.size());
  double rr = r.squaredNorm();
  for (int i = 0; i < iterations && rr >= residual_tol; ++i) {
    // step along the conjugate direction p, then make the next direction A-conjugate
    apply(p, ap);
    const double alpha = rr / p.dot(ap);
    x += alpha * p;
    r -= alpha * ap;
    const double rr_next = r.squaredNorm();
    p = r + (rr_next / rr) * p;
    rr = rr_next;
  }
  return x;
}

double TrpoSurrogate(const GaussianPolicy& policy, RowsRef z, RowsRef act, const Vector& old_log_prob,
                     const Vector& advantages, double entropy_coef, Vector* grad) {
  EVB_THROW_UNLESS(old_log_prob.size() == z.rows() && advantages.size() == z.rows() && z.rows() > 0,
                   "the surrogate needs one old log-probability and advantage per row");
  nn::MlpWorkspace ws;
  const Vector ratio = (policy.LogProb(z, act, ws) - old_log_prob).array().exp();
  const auto n = static_cast<double>(z.rows());
  if (grad != nullptr) {
    // dL/dtheta = mean_i ratio_i adv_i d log pi_i / dtheta + entropy_coef dH/dlog sigma (= 1 each)
    grad->resize(policy.num_params());
    policy.LogProbBackward(ws, act, (ratio.array() * advantages.array() / n).matrix(), *grad);
    grad->tail(policy.act_dim()).array() += entropy_coef;
  }
  return ratio.dot(advantages) / n + entropy_coef * policy.Entropy();
}

TrpoUpdater::TrpoUpdater(const TrpoOptions& options) : options_(options) {
  EVB_THROW_UNLESS(options.steps_per_batch >= 1,
                   "TRPO steps_per_batch must be >= 1, got " << options.steps_per_batch);
  EVB_THROW_UNLESS(options.max_kl > 0 && std::isfinite(options.max_kl),
                   "TRPO max_kl must be > 0, got " << options.max_kl);
  EVB_THROW_UNLESS(options.cg_iterations >= 1 && options.line_search_steps >= 1,
                   "TRPO needs cg_iterations >= 1 and line_search_steps >= 1");
  EVB_THROW_UNLESS(options.cg_damping >= 0 && options.kl_accept_factor >= 1,
                   "TRPO cg_damping must be >= 0 and kl_accept_factor >= 1");
}

RolloutSettings TrpoUpdater::rollout_settings() const {
  return {options_.steps_per_batch, options_.gamma, options_.lambda};
}

UpdateStats TrpoUpdater::Update(Agent& agent, const UpdateBatch& batch, Rng& rng) {
  GaussianPolicy& pi = agent.policy;
  const Vector adv = Standardize(batch.advantages);
  const Vector theta_old = pi.params();
  UpdateStats stats;
  stats.line_search_steps = -1;

  // surrogate gradient at theta_old
  Vector g;
  const double surr_before =
      TrpoSurrogate(pi, batch.z, batch.act, batch.old_log_prob, adv, options_.entropy_coef, &g);
  if (g.allFinite() && g.squaredNorm() > 0) {
    // natural gradient direction: CG on (F + damping I) s = g with Fisher-vector products
    nn::MlpWorkspace ws;
    pi.Forward(batch.z, ws);
    const auto damped_fvp = [&](const Vector& v, Vector& out) {
      out.resize(v.size());
      pi.FisherVectorProduct(ws, v, out);
      out += options_.cg_damping * v;
    };
    const Vector stepdir = ConjugateGradient(damped_fvp, g, options_.cg_iterations, options_.cg_residual_tol);
    Vector fs;
    damped_fvp(stepdir, fs);
    // scale to the trust region: 0.5 s^T A s = max_kl
    const double shs = 0.5 * stepdir.dot(fs);
    if (std::isfinite(shs) && shs > 0) {
      const Vector fullstep = stepdir / std::sqrt(shs / options_.max_kl);
      const RowMatrix old_mean = pi.Mean(batch.z);
      const Vector old_log_std = pi.log_std();
      // backtracking: halve until the surrogate improves inside 1.5 max_kl
      double step = 1.0;
      for (int k = 0; k < options_.line_search_steps; ++k, step *= 0.5) {
        const Vector candidate = theta_old + step * fullstep;
        if (!candidate.allFinite()) continue;
        pi.SetParams(candidate);
        const double surr =
            TrpoSurrogate(pi, batch.z, batch.act, batch.old_log_prob, adv, options_.entropy_coef);
        const double kl = GaussianPolicy::Kl(old_mean, old_log_std, pi.Mean(batch.z), pi.log_std()).mean();
        if (!std::isfinite(surr) || !std::isfinite(kl)) continue;
        if (kl > options_.kl_accept_factor * options_.max_kl || surr - surr_before < 0) continue;
        stats.line_search_steps = k;
        stats.surrogate_gain = surr - surr_before;
        stats.kl = kl;
        break;
      }
    }
  }
  if (stats.line_search_steps < 0) pi.SetParams(theta_old);

  // value function regression on the returns
  stats.value_loss = agent.value.Fit(batch.z, batch.returns, rng);
  stats.entropy = pi.Entropy();
  ++updates_;
  return stats;
}

void TrpoUpdater::Save(ByteWriter& out) const {
  out.Put<uint32_t>(kTrpoTag);
  out.Put<int64_t>(updates_);
}

void TrpoUpdater::Load(ByteReader& in) {
  if (in.Get<uint32_t>() != kTrpoTag) throw FormatError("corrupt: TRPO state record tag not found");
  const auto updates = in.Get<int64_t>();
  if (updates < 0) throw FormatError("corrupt: negative TRPO update count");
  updates_ = updates;
}

}  // namespace evb::rl
