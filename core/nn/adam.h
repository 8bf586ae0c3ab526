#pragma once

#include <cstdint>

#include <Eigen/Dense>

#include "core/base/serialize.h"
#include "core/base/types.h"

namespace evb::nn {

/// Adam hyper-parameters (Kingma & Ba 2015); the defaults are tf.train.AdamOptimizer's, which
/// RED's release used with learning_rate 1e-3.
struct AdamOptions {
  double learning_rate = 1e-3;  ///< step size alpha, > 0
  double beta1 = 0.9;           ///< first-moment decay, in [0, 1)
  double beta2 = 0.999;         ///< second-moment decay, in [0, 1)
  double epsilon = 1e-8;        ///< added to sqrt(v) in the denominator, > 0
};

/// Adam over one flat parameter vector (e.g. Mlp::params()), stateful.
///
/// Step t (1-based): m = b1 m + (1 - b1) g; v = b2 v + (1 - b2) g^2;
/// theta -= alpha_t m / (sqrt(v) + eps) with alpha_t = alpha sqrt(1 - b2^t) / (1 - b1^t).
/// This is the paper's "efficient" ordering (Sec. 2) and exactly TensorFlow's update.
///
/// Threading: not thread-safe; one optimiser per parameter vector.
class Adam {
 public:
  /// An optimiser for num_params parameters; throws InputError for bad options.
  explicit Adam(Eigen::Index num_params, const AdamOptions& options = {});

  /// One update of params (in place) from the gradient of the loss to be minimised.
  void Step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grad);
  /// Clears the moments and the step count (options are kept).
  void Reset();

  /// The hyper-parameters in use.
  const AdamOptions& options() const { return options_; }
  /// Changes the step size for the following steps (schedules); must be > 0 and finite.
  void set_learning_rate(double learning_rate);
  /// Number of Step calls since construction or Reset.
  int64_t steps() const { return steps_; }
  /// Length of the parameter vector this optimiser updates.
  Eigen::Index num_params() const { return m_.size(); }
  /// The moment estimates m and v (uncorrected).
  const Vector& first_moment() const { return m_; }
  const Vector& second_moment() const { return v_; }

  /// Writes / reads options, step count and moments (checkpointing); Load throws FormatError for
  /// truncated or inconsistent bytes.
  void Save(ByteWriter& out) const;
  static Adam Load(ByteReader& in);

 private:
  static void Validate(const AdamOptions& options);

  AdamOptions options_;
  int64_t steps_ = 0;
  Vector m_;
  Vector v_;
};

}  // namespace evb::nn
