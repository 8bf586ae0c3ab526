#pragma once

#include <cstdint>
#include <vector>

#include "core/base/serialize.h"
#include "core/base/types.h"
#include "core/nn/mlp.h"
#include "core/base/random.h"

namespace evb::rl {

/// Architecture and initialisation of a GaussianPolicy; the defaults are the paper's policy
/// (method.md "RL": 2 x 100 tanh) with OpenAI baselines' initialisation (normc 1.0 hidden, 0.01
/// output, log-std 0).
struct PolicyOptions {
  std::vector<int> hidden = {100, 100};               ///< hidden layer widths
  nn::Activation activation = nn::Activation::kTanh;  ///< hidden activation (the output is linear)
  double init_log_std = 0.0;                          ///< initial log standard deviation, every dimension
  double output_scale = 0.01;                         ///< normc scale of the mean's output layer
};

/// An MLP in -> hidden... -> out with `activation` on the hidden layers and a linear output layer
/// (the policy mean and value networks); parameters start at zero.
nn::Mlp MakeHiddenMlp(int in, const std::vector<int>& hidden, int out, nn::Activation activation);

/// A diagonal Gaussian policy pi(a | z) = N(mu(z), diag(sigma^2)) with the mean from an MLP of the
/// (normalised) observation z and a state-independent log standard deviation vector.
///
/// Parameters form one flat vector theta = [mean MLP parameters (nn::Mlp order), log sigma], so
/// the gradient helpers, the Fisher-vector product and SetParams compose with flat optimisers
/// (Adam, conjugate gradient). Inputs are normalised observations: the caller applies the
/// ObservationNormalizer (see Agent).
///
/// Threading: const members are safe for concurrent callers (each with its own workspace and
/// generator); SetParams / mutable access are not.
class GaussianPolicy {
 public:
  /// An empty policy, to be filled by Load.
  GaussianPolicy() = default;
  /// A policy for obs_dim inputs and act_dim actions, initialised from `seed`; throws
  /// InputError for bad dimensions or options.
  GaussianPolicy(int obs_dim, int act_dim, const PolicyOptions& options, uint64_t seed);

  /// Input (normalised observation) and action widths.
  int obs_dim() const { return mean_.input_dim(); }
  int act_dim() const { return mean_.output_dim(); }
  /// Length of params(): the mean network's parameters plus act_dim() log-stds.
  Eigen::Index num_params() const { return mean_.num_params() + log_std_.size(); }
  /// The flat parameters theta = [mean MLP, log sigma].
  Vector params() const;
  /// Replaces theta; throws InputError on a length mismatch or non-finite values.
  void SetParams(const Eigen::Ref<const Vector>& params);

  /// The mean network and the log-std vector.
  const nn::Mlp& mean_net() const { return mean_; }
  const Vector& log_std() const { return log_std_; }

  /// The mean action mu(z) (n x act_dim): the deterministic action for evaluation.
  RowMatrix Mean(RowsRef z) const;
  /// One action per row, mu(z) + sigma .* eps with eps ~ N(0, I) drawn row by row from rng.
  RowMatrix Sample(RowsRef z, Rng& rng) const;
  /// log pi(a_i | z_i) per row.
  Vector LogProb(RowsRef z, RowsRef act) const;
  /// Differential entropy of the Gaussian (the same for every state):
  /// sum_j (log sigma_j + 0.5 log(2 pi e)).
  double Entropy() const;

  /// log pi(a_i | z_i) per row from a forward pass kept in ws (for LogProbBackward and
  /// FisherVectorProduct on the same batch).
  Vector LogProb(RowsRef z, RowsRef act, nn::MlpWorkspace& ws) const;
  /// After LogProb(z, act, ws): grad = sum_i weights_i * d log pi(a_i | z_i) / d theta
  /// (num_params(); overwritten). The loss's averaging belongs in the weights.
  void LogProbBackward(nn::MlpWorkspace& ws, RowsRef act, const Vector& weights,
                       Eigen::Ref<Vector> grad) const;
  /// After Forward(z, ws) or LogProb(z, act, ws) on a batch of n rows: the product of
  /// the Fisher information averaged over the batch with v, F v = (1/n) sum_i J_i^T diag(1/sigma^2)
  /// J_i v_mu for the mean block (J_i the mean network's parameter Jacobian at z_i; one tangent and
  /// one backward pass, no matrices) and 2 v_logsigma for the log-std block. F is the Hessian of
  /// the batch-mean KL(pi_old || pi_theta) at theta = theta_old.
  void FisherVectorProduct(nn::MlpWorkspace& ws, const Eigen::Ref<const Vector>& v,
                           Eigen::Ref<Vector> out) const;
  /// Runs the mean network's forward pass on z into ws (for FisherVectorProduct).
  const RowMatrix& Forward(RowsRef z, nn::MlpWorkspace& ws) const;

  /// Per-row KL(p || q) between diagonal Gaussians with means mean_p, mean_q (n x d) and
  /// state-independent log-stds log_std_p, log_std_q (d).
  static Vector Kl(RowsRef mean_p, const Vector& log_std_p, RowsRef mean_q, const Vector& log_std_q);
  /// Batch-mean KL(this || other) on the rows z (the two policies must have the same shape).
  double MeanKl(const GaussianPolicy& other, RowsRef z) const;

  /// Appends a tagged record (mean network, log-std); Load throws FormatError on a bad record.
  void Save(ByteWriter& out) const;
  static GaussianPolicy Load(ByteReader& in);

  /// Same architecture and bit-identical parameters.
  bool operator==(const GaussianPolicy& other) const;

 private:
  nn::Mlp mean_;
  Vector log_std_;
};

}  // namespace evb::rl
