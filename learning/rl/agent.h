#pragma once

#include <cstdint>

#include "core/base/serialize.h"
#include "core/base/types.h"
#include "learning/rl/gaussian_policy.h"
#include "learning/rl/observation_normalizer.h"
#include "core/base/random.h"
#include "learning/rl/value_function.h"

namespace evb::rl {

/// Everything a learner trains: the observation normaliser shared by the policy and the value
/// function (as in baselines' TRPO), the Gaussian policy and the value function. Acting needs
/// only the normaliser and the policy (SaveActor / LoadActor: what a rollout worker receives).
///
/// Threading: const members are safe for concurrent callers, each with its own generator.
struct Agent {
  ObservationNormalizer normalizer;
  GaussianPolicy policy;
  ValueFunction value;

  /// A fresh agent: normaliser with baselines' defaults, policy and value function initialised
  /// from seed and seed + 1.
  static Agent Make(int obs_dim, int act_dim, const PolicyOptions& policy_options,
                    const ValueOptions& value_options, uint64_t seed);

  /// Observation and action widths (the policy's).
  int obs_dim() const { return policy.obs_dim(); }
  int act_dim() const { return policy.act_dim(); }
  /// A sampled action for one raw observation (before the environment's clipping).
  Vector Act(const Vector& obs, Rng& rng) const;
  /// The deterministic mean action for one raw observation (evaluation).
  Vector MeanAction(const Vector& obs) const;

  /// Appends normaliser, policy and value function; Load throws FormatError on bad bytes.
  void Save(ByteWriter& out) const;
  static Agent Load(ByteReader& in);
  /// Appends / reads only the normaliser and the policy (the acting part); LoadActor leaves the
  /// value function empty.
  void SaveActor(ByteWriter& out) const;
  static Agent LoadActor(ByteReader& in);
};

}  // namespace evb::rl
