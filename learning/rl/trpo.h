#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "core/base/types.h"
#include "learning/rl/policy_updater.h"

namespace evb::rl {

/// TRPO settings; the defaults are the paper's (method.md "RL": OpenAI baselines' TRPO with 1024
/// steps a batch, max KL 0.01, 10 CG iterations, damping 0.1, gamma = lambda = 0.97) and
/// baselines' line search (10 halvings, accept when the surrogate improves and the KL is at most
/// 1.5 max_kl) and entropy coefficient 0. The value function's schedule is in ValueOptions.
struct TrpoOptions {
  int steps_per_batch = 1024;
  double gamma = 0.97;
  double lambda = 0.97;
  double max_kl = 0.01;            ///< trust region radius delta on the batch-mean KL
  int cg_iterations = 10;          ///< conjugate gradient iterations
  double cg_damping = 0.1;         ///< added to the Fisher: (F + damping I) x = g
  double cg_residual_tol = 1e-10;  ///< CG stops early when r^T r falls below this
  int line_search_steps = 10;      ///< backtracking halvings of the full step
  double kl_accept_factor = 1.5;   ///< a candidate is rejected when its KL exceeds this times max_kl
  double entropy_coef = 0.0;       ///< entropy bonus in the surrogate
};

/// Solves A x = b for symmetric positive definite A given only products A p (baselines' cg:
/// x0 = 0, at most `iterations` steps, stopping when r^T r < residual_tol).
Vector ConjugateGradient(const std::function<void(const Vector& p, Vector& ap)>& apply, const Vector& b,
                         int iterations, double residual_tol);

/// The TRPO surrogate L(theta) = mean_i exp(log pi_theta(a_i|z_i) - old_log_prob_i) adv_i +
/// entropy_coef H(pi_theta); writes dL/dtheta into grad when not null.
double TrpoSurrogate(const GaussianPolicy& policy, RowsRef z, RowsRef act, const Vector& old_log_prob,
                     const Vector& advantages, double entropy_coef, Vector* grad = nullptr);

/// Trust region policy optimisation (Schulman et al. 2015) as in OpenAI baselines' trpo_mpi:
/// advantages standardised; g = grad of the surrogate at theta_old; s = CG solve of
/// (F + damping I) s = g with Fisher-vector products (GaussianPolicy::FisherVectorProduct);
/// full step s / sqrt(s^T (F + damping I) s / (2 max_kl)); backtracking line search on the
/// surrogate with the KL constraint (no step when none is accepted); then the value function is
/// fitted on the returns (ValueFunction::Fit).
class TrpoUpdater : public PolicyUpdater {
 public:
  /// Throws InputError for options out of range.
  explicit TrpoUpdater(const TrpoOptions& options = {});
  std::string name() const override { return "trpo"; }
  RolloutSettings rollout_settings() const override;
  UpdateStats Update(Agent& agent, const UpdateBatch& batch, Rng& rng) override;
  /// The state is the update count.
  void Save(ByteWriter& out) const override;
  void Load(ByteReader& in) override;

  /// The options in use and the number of updates done.
  const TrpoOptions& options() const { return options_; }
  int64_t updates() const { return updates_; }

 private:
  TrpoOptions options_;
  int64_t updates_ = 0;
};

}  // namespace evb::rl
