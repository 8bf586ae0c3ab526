#include "learning/rl/behavior_cloning.h"

#include <algorithm>

#include "core/base/check.h"
#include "core/nn/adam.h"
#include "core/base/random.h"
#include "learning/rl/value_function.h"

namespace evb::rl {

double BcLossValue(const GaussianPolicy& policy, RowsRef z, RowsRef act, BcLoss loss, Vector* grad) {
  EVB_THROW_UNLESS(z.rows() > 0 && act.rows() == z.rows(),
                   "behaviour cloning needs matching, non-empty rows");
  const auto n = static_cast<double>(z.rows());
  nn::MlpWorkspace ws;
  if (loss == BcLoss::kNegativeLogLikelihood) {
    // -mean log pi: LogProbBackward with weights -1/n
    const Vector logp = policy.LogProb(z, act, ws);
    if (grad != nullptr) {
      grad->resize(policy.num_params());
      policy.LogProbBackward(ws, act, Vector::Constant(z.rows(), -1.0 / n), *grad);
    }
    return -logp.mean();
  }
  // mean squared error of the mean action: d/dmu = 2 (mu - a) / n, log-std untouched
  const RowMatrix diff = policy.Forward(z, ws) - act;
  if (grad != nullptr) {
    grad->setZero(policy.num_params());
    const RowMatrix d_mu = diff * (2.0 / n);
    policy.mean_net().Backward(ws, d_mu, grad->head(policy.mean_net().num_params()));
  }
  return diff.squaredNorm() / n;
}

BcReport BehaviorClone(Agent& agent, RowsRef obs, RowsRef act, const BcOptions& options) {
  EVB_THROW_UNLESS(obs.rows() > 0 && act.rows() == obs.rows(),
                   "behaviour cloning needs as many action rows as observation rows (got "
                       << obs.rows() << " and " << act.rows() << ")");
  EVB_THROW_UNLESS(obs.cols() == agent.obs_dim() && act.cols() == agent.act_dim(),
                   "expert rows have " << obs.cols() << " + " << act.cols() << " columns, the agent expects "
                                       << agent.obs_dim() << " + " << agent.act_dim());
  EVB_THROW_UNLESS(options.epochs >= 0 && options.minibatch >= 1,
                   "behaviour cloning needs epochs >= 0 and minibatch >= 1");
  if (options.fit_normalizer) agent.normalizer.Update(obs);
  const RowMatrix z = agent.normalizer.Apply(obs);
  GaussianPolicy& pi = agent.policy;
  nn::AdamOptions ao;
  ao.learning_rate = options.learning_rate;
  nn::Adam adam(pi.num_params(), ao);
  Rng rng(options.seed);
  BcReport report;
  report.loss.push_back(BcLossValue(pi, z, act, options.loss));
  const auto rows = static_cast<size_t>(z.rows());
  const size_t mb = std::min(rows, static_cast<size_t>(options.minibatch));
  Vector theta = pi.params();
  Vector grad;
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    // one shuffled pass of adam steps
    const std::vector<Eigen::Index> order = RandomPermutation(z.rows(), rng);
    for (size_t begin = 0; begin < rows; begin += mb) {
      const size_t end = std::min(rows, begin + mb);
      BcLossValue(pi, GatherRows(z, order, begin, end), GatherRows(act, order, begin, end), options.loss,
                  &grad);
      adam.Step(theta, grad);
      pi.SetParams(theta);
    }
    report.loss.push_back(BcLossValue(pi, z, act, options.loss));
  }
  return report;
}

}  // namespace evb::rl
