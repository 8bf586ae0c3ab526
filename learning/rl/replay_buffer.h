#pragma once

#include <cstdint>
#include <vector>

#include "core/base/serialize.h"
#include "learning/rl/float_mlp.h"
#include "core/base/random.h"

namespace evb::rl {

/// A sampled minibatch of transitions (s, a, r, s', terminal).
struct ReplayBatch {
  FloatRows obs;        ///< n x obs_dim
  FloatRows act;        ///< n x act_dim (the policy's squashed action in (-1, 1))
  FloatVector reward;   ///< n, the learned reward scored when the transition was added
  FloatRows next_obs;   ///< n x obs_dim: s_{t+1} (the final observation of a truncated episode)
  FloatVector terminal; ///< n, 1 when s_{t+1} is a true termination (leads to the absorbing state)
};

/// A fixed-capacity ring of transitions for off-policy learning, stored in float32. The reward
/// is stationary (a fitted support model), so each transition is scored once, when added, and
/// keeps that reward however often it is replayed. Only true terminations are marked terminal:
/// a time-limit truncation keeps its real s_{t+1} and is bootstrapped like any other step.
///
/// Threading: not thread-safe.
class ReplayBuffer {
 public:
  ReplayBuffer() = default;
  /// An empty buffer for capacity (>= 1) transitions; InputError for bad sizes.
  ReplayBuffer(int64_t capacity, int obs_dim, int act_dim);

  /// Appends one transition, overwriting the oldest once full; InputError on a width mismatch or
  /// a non-finite value.
  void Add(const Eigen::Ref<const FloatRows>& obs, const Eigen::Ref<const FloatRows>& act, float reward,
           const Eigen::Ref<const FloatRows>& next_obs, bool terminal);

  /// n transitions drawn uniformly with replacement by rng (the same generator state gives the
  /// same batch); InputError when the buffer is empty.
  void Sample(int n, Rng& rng, ReplayBatch* out) const;
  /// Fills rows [first, first + n) of out, already sized for them (Sample's rows, drawn the same
  /// way): a minibatch mixed from two buffers; InputError when empty or out is too small.
  void SampleRows(int n, Rng& rng, ReplayBatch* out, int first) const;

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  /// Transitions added since construction (including overwritten ones).
  int64_t added() const { return added_; }
  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }

  /// Appends / reads the whole buffer (checkpoints; a 1M-transition Hopper buffer is ~100 MB).
  void Save(ByteWriter& out) const;
  static ReplayBuffer Load(ByteReader& in);

 private:
  int64_t capacity_ = 0, size_ = 0, next_ = 0, added_ = 0;
  int obs_dim_ = 0, act_dim_ = 0;
  FloatRows obs_, act_, next_obs_;
  FloatVector reward_, terminal_;
};

/// A minibatch of first_n rows from first, then n - first_n rows from second (the same widths),
/// each part drawn as Sample draws; InputError when a part's buffer is empty or first_n is
/// outside [0, n]. Demonstration replay at a fixed share (SacTrainerOptions::demo_share).
void SampleMixed(const ReplayBuffer& first, int first_n, const ReplayBuffer& second, int n, Rng& rng,
                 ReplayBatch* out);

}  // namespace evb::rl
