#include "learning/rl/agent.h"

#include "core/base/check.h"

namespace evb::rl {

Agent Agent::Make(int obs_dim, int act_dim, const PolicyOptions& policy_options,
                  const ValueOptions& value_options, uint64_t seed) {
  Agent a;
  a.normalizer = ObservationNormalizer(obs_dim);
  a.policy = GaussianPolicy(obs_dim, act_dim, policy_options, seed);
  a.value = ValueFunction(obs_dim, value_options, seed + 1);
  return a;
}

Vector Agent::Act(const Vector& obs, Rng& rng) const {
  return policy.Sample(normalizer.Apply(obs.transpose()), rng).row(0).transpose();
}

Vector Agent::MeanAction(const Vector& obs) const {
  return policy.Mean(normalizer.Apply(obs.transpose())).row(0).transpose();
}

void Agent::SaveActor(ByteWriter& out) const {
  normalizer.Save(out);
  policy.Save(out);
}

Agent Agent::LoadActor(ByteReader& in) {
  Agent a;
  a.normalizer = ObservationNormalizer::Load(in);
  a.policy = GaussianPolicy::Load(in);
  if (a.normalizer.dim() != a.policy.obs_dim())
    throw FormatError("corrupt: normaliser dimension " + std::to_string(a.normalizer.dim()) +
                      " disagrees with the policy's input " + std::to_string(a.policy.obs_dim()));
  return a;
}

void Agent::Save(ByteWriter& out) const {
  SaveActor(out);
  value.Save(out);
}

Agent Agent::Load(ByteReader& in) {
  Agent a = LoadActor(in);
  a.value = ValueFunction::Load(in);
  if (a.value.obs_dim() != a.policy.obs_dim())
    throw FormatError("corrupt: value function input " + std::to_string(a.value.obs_dim()) +
                      " disagrees with the policy's " + std::to_string(a.policy.obs_dim()));
  return a;
}

}  // namespace evb::rl
