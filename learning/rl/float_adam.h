#pragma once

#include <cstdint>

#include "core/base/serialize.h"
#include "learning/rl/float_mlp.h"

namespace evb::rl {

/// Adam (Kingma & Ba 2015) over a flat float32 vector, for the off-policy learner's networks and
/// its entropy temperature. Step t: m = b1 m + (1 - b1) g; v = b2 v + (1 - b2) g^2;
/// theta -= lr sqrt(1 - b2^t) / (1 - b1^t) m / (sqrt(v) + eps), nn::Adam's ordering in float.
///
/// Threading: not thread-safe.
class FloatAdam {
 public:
  FloatAdam() = default;
  /// An optimiser for num_params parameters; InputError for a bad rate or betas.
  FloatAdam(Eigen::Index num_params, float learning_rate, float beta1 = 0.9f, float beta2 = 0.999f,
            float epsilon = 1e-8f);

  /// One step of params (in place) down the gradient; InputError on a length mismatch.
  void Step(Eigen::Ref<FloatVector> params, const FloatVector& grad);

  int64_t steps() const { return steps_; }
  float learning_rate() const { return learning_rate_; }

  /// Appends / reads the hyper-parameters, step count and moments (checkpoints).
  void Save(ByteWriter& out) const;
  static FloatAdam Load(ByteReader& in);

 private:
  float learning_rate_ = 3e-4f, beta1_ = 0.9f, beta2_ = 0.999f, epsilon_ = 1e-8f;
  int64_t steps_ = 0;
  FloatVector m_, v_;
};

}  // namespace evb::rl
