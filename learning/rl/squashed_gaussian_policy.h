#pragma once

#include <cstdint>
#include <vector>

#include "core/base/serialize.h"
#include "learning/rl/float_mlp.h"

namespace evb::rl {

/// One reparameterised draw of a SquashedGaussianPolicy for a batch of n observations, with
/// what its backward pass needs.
struct SquashedSample {
  FloatRows eps;         ///< n x d standard normal noise (given by the caller)
  FloatRows log_std;     ///< n x d, log sigma(s) after the soft bound
  FloatRows pre_tanh;    ///< n x d, u = mu(s) + sigma(s) .* eps
  FloatRows action;      ///< n x d, a = tanh(u), in (-1, 1)
  FloatVector log_prob;  ///< n, log pi(a | s) of the squashed action
};

/// The tanh-squashed Gaussian actor of SAC (Haarnoja et al. 2018, appendix C): an MLP maps the
/// observation to [mu, r] (2d outputs), log sigma = lo + (hi - lo)(tanh(r) + 1)/2 keeps the
/// log-std in [lo, hi] = [kLogStdMin, kLogStdMax] with a gradient everywhere, u ~ N(mu, sigma^2)
/// and a = tanh(u). Its density is
///   log pi(a | s) = sum_j [ log N(u_j; mu_j, sigma_j) - log(1 - tanh(u_j)^2) ],
/// the last term computed as 2 (log 2 - u - softplus(-2u)), which stays finite where tanh(u)
/// rounds to +-1. Actions live in (-1, 1); the caller maps them to the environment's bounds.
///
/// Threading: const members with caller-owned workspaces are safe for concurrent callers.
class SquashedGaussianPolicy {
 public:
  static constexpr float kLogStdMin = -5.0f;
  static constexpr float kLogStdMax = 2.0f;

  SquashedGaussianPolicy() = default;
  /// obs_dim -> hidden... -> 2 act_dim, initialised from seed (the output layer scaled down so
  /// the first actions are near 0 with a middling sigma); InputError for bad sizes.
  SquashedGaussianPolicy(int obs_dim, int act_dim, const std::vector<int>& hidden, uint64_t seed);

  int obs_dim() const { return net_.input_dim(); }
  int act_dim() const { return net_.output_dim() / 2; }
  const FloatMlp& net() const { return net_; }
  FloatMlp& mutable_net() { return net_; }

  /// The reparameterised sample for observations obs (n x obs_dim) and noise eps (n x act_dim),
  /// keeping the network's pass in ws for Backward. InputError on a shape mismatch.
  void Sample(const Eigen::Ref<const FloatRows>& obs, const FloatRows& eps, FloatMlpWorkspace& ws,
              SquashedSample* out) const;
  /// The deterministic action tanh(mu(s)) (evaluation).
  FloatRows MeanAction(const Eigen::Ref<const FloatRows>& obs) const;

  /// After Sample(obs, eps, ws, &sample): the gradient with respect to the network's parameters
  /// of a loss L whose partial derivatives are d_action = dL/da (n x act_dim) and d_log_prob =
  /// dL/dlog pi (n), through a = tanh(mu + sigma eps) with eps held fixed (the
  /// reparameterisation trick). *grad is resized and overwritten.
  void Backward(FloatMlpWorkspace& ws, const SquashedSample& sample, const FloatRows& d_action,
                const FloatVector& d_log_prob, FloatVector* grad) const;

  void Save(ByteWriter& out) const;
  static SquashedGaussianPolicy Load(ByteReader& in);

 private:
  FloatMlp net_;
};

}  // namespace evb::rl
