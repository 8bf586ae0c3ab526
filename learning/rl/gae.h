#pragma once

#include <cstdint>
#include <vector>

#include "core/base/types.h"

namespace evb::rl {

/// How a step ends (or does not end) its trajectory segment.
enum class StepEnd : uint8_t {
  kNone = 0,        ///< the next step continues the episode: bootstrap from values[t + 1]
  kTerminated = 1,  ///< the environment's health check ended the episode: no bootstrap (V = 0)
  kTruncated = 2,   ///< the step limit or the end of the batch cut the episode: bootstrap V(s_{t+1})
};

/// Advantages and value targets of one batch.
struct GaeResult {
  Vector advantages;  ///< A_t = sum_k (gamma lambda)^k delta_{t+k} within the segment
  Vector returns;     ///< the value targets A_t + V(s_t) (the TD(lambda) return)
};

/// Generalised advantage estimation (Schulman et al. 2016) over a batch of consecutive steps that
/// may hold several episodes: delta_t = r_t + gamma V_next - V(s_t) with V_next = values[t + 1]
/// inside an episode, bootstrap[t] = V(s_{t+1}) (the observation Step returned, not the reset one)
/// where ends[t] is kTruncated, and 0 where it is kTerminated; the recursion
/// A_t = delta_t + gamma lambda A_{t+1} restarts after every end. bootstrap is read only at
/// kTruncated steps. Throws InputError on size mismatches, gamma or lambda outside [0, 1], or a
/// last step marked kNone (the batch's last step must end its segment).
GaeResult ComputeGae(const Vector& rewards, const Vector& values, const Vector& bootstrap,
                     const std::vector<StepEnd>& ends, double gamma, double lambda);

}  // namespace evb::rl
