#pragma once

#include <cstdint>
#include <vector>

#include "core/base/serialize.h"
#include "core/base/types.h"
#include "core/nn/adam.h"
#include "core/nn/mlp.h"
#include "core/base/random.h"

namespace evb::rl {

/// Architecture and fitting schedule of a ValueFunction; the defaults are the paper's TRPO value
/// function (method.md "RL": Adam, 5 iterations at 1e-3; OpenAI baselines' minibatches of 64,
/// normc initialisation with output scale 1).
struct ValueOptions {
  std::vector<int> hidden = {100, 100};               ///< hidden layer widths
  nn::Activation activation = nn::Activation::kTanh;  ///< hidden activation (the output is linear)
  double learning_rate = 1e-3;                        ///< Adam step size of Fit
  int epochs = 5;                                     ///< passes over the batch per Fit
  int minibatch = 64;                                 ///< rows per Adam step (a final partial one is dropped)
};

/// A state-value network V(z) (an MLP with one linear output) of the normalised observation, with
/// the Adam state of its regression kept across fits (as baselines' TRPO does).
///
/// Threading: Predict and MeanSquaredError are const and safe for concurrent callers; Fit is not.
class ValueFunction {
 public:
  /// An empty value function, to be filled by Load.
  ValueFunction() = default;
  /// A value network for obs_dim inputs initialised from `seed`; throws InputError on bad options.
  ValueFunction(int obs_dim, const ValueOptions& options, uint64_t seed);

  int obs_dim() const { return net_.input_dim(); }
  /// V(z_i) per row.
  Vector Predict(RowsRef z) const;
  /// The loss mean_i (V(z_i) - target_i)^2; writes its parameter gradient into grad when not null.
  double MeanSquaredError(RowsRef z, const Vector& targets, Vector* grad = nullptr) const;
  /// Regresses V on targets: options().epochs shuffled passes of minibatch Adam steps on the mean
  /// squared error (with fewer rows than a minibatch, one full-batch step per epoch). Returns the
  /// loss on all rows after fitting.
  double Fit(RowsRef z, const Vector& targets, Rng& rng);

  const ValueOptions& options() const { return options_; }
  const nn::Mlp& net() const { return net_; }
  /// For learners that optimise the value network inside a joint loss (PPO).
  nn::Mlp& mutable_net() { return net_; }
  const nn::Adam& optimizer() const { return adam_; }

  /// Appends a tagged record (options, network, Adam state); Load throws FormatError.
  void Save(ByteWriter& out) const;
  static ValueFunction Load(ByteReader& in);

 private:
  ValueOptions options_;
  nn::Mlp net_;
  nn::Adam adam_{0};
};

/// Rows `order[begin, end)` of m, gathered (a minibatch).
RowMatrix GatherRows(RowsRef m, const std::vector<Eigen::Index>& order, size_t begin, size_t end);
/// Entries `order[begin, end)` of v, gathered.
Vector GatherEntries(const Vector& v, const std::vector<Eigen::Index>& order, size_t begin, size_t end);

}  // namespace evb::rl
