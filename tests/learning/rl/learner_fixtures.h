#pragma once

#include <cstdint>
#include <memory>
#include <numeric>
#include <vector>

#include "learning/rl/agent.h"
#include "learning/rl/rollout.h"
#include "learning/rl/trainer.h"
#include "tests/learning/rl/point_mass_env.h"
#include "tests/learning/rl/test_util.h"

namespace evb::rl::testing {

/// A 3-input, 2-action policy with hidden layers 6 and 5 and an output layer of normal scale.
inline GaussianPolicy SmallPolicy(uint64_t seed) {
  PolicyOptions o;
  o.hidden = {6, 5};
  o.output_scale = 1.0;
  return GaussianPolicy(3, 2, o, seed);
}

/// A copy of p with Gaussian noise of standard deviation `scale` added to every parameter.
inline GaussianPolicy Perturbed(const GaussianPolicy& p, double scale, uint64_t seed) {
  GaussianPolicy q = p;
  q.SetParams(p.params() + RandomVector(p.num_params(), seed, scale));
  return q;
}

/// A 2 x 32 tanh agent for the point mass (small enough for fast tests).
inline Agent PointMassAgent(uint64_t seed) {
  PolicyOptions po;
  po.hidden = {32, 32};
  ValueOptions vo;
  vo.hidden = {32, 32};
  return Agent::Make(2, 1, po, vo, seed);
}

/// Mean deterministic return over 20 evaluation episodes (fixed seeds).
inline double MeanEvaluationReturn(sim::Environment& env, const Agent& agent) {
  const std::vector<double> r = EvaluateReturns(env, agent, 20, 1000);
  return std::accumulate(r.begin(), r.end(), 0.0) / static_cast<double>(r.size());
}

/// A short training run on the point mass from PointMassAgent(1) and trainer seed 7, with the
/// mean evaluation return before and after it.
struct PointMassRun {
  PointMassRun(std::unique_ptr<PolicyUpdater> updater, int iterations) {
    Agent agent = PointMassAgent(1);
    before = MeanEvaluationReturn(env, agent);
    trainer = std::make_unique<Trainer>(env, std::move(agent), std::move(updater), 7);
    trainer->Train(iterations, nullptr);
    after = MeanEvaluationReturn(env, trainer->agent());
  }

  PointMass env;
  std::unique_ptr<Trainer> trainer;
  double before = 0.0;
  double after = 0.0;
};

}  // namespace evb::rl::testing
