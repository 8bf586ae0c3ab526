#pragma once

#include <chrono>
#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <optional>
#include <string>

#include "evblcm/policy_update.hpp"
#include "evblcm/rollout_batch.hpp"
#include "learning/rl/rollout.h"
#include "protocol/channel.h"

namespace evb::workers {

/// The two channels of the rollout wire, keyed alike (docs/security.md): the learner publishes
/// updates and receives batches, a worker the other way round.
struct RolloutChannels {
  RolloutChannels(lcm::LCM& policy_lcm, const std::string& policy_channel, lcm::LCM& batch_lcm,
                  const std::string& batch_channel, std::shared_ptr<const protocol::AuthKey> auth_key,
                  std::chrono::milliseconds auth_window)
      : updates(policy_lcm, policy_channel, protocol::KeyedOptions(auth_key, auth_window)),
        batches(batch_lcm, batch_channel, protocol::KeyedOptions(auth_key, auth_window)) {}
  protocol::Channel<evblcm::policy_update> updates;
  protocol::Channel<evblcm::rollout_batch> batches;
};

/// Fills the batch fields of msg (steps, dims, every array and its size field) from batch; the
/// ids, status and statistics are left as they are.
void BatchToWire(const rl::RolloutBatch& batch, evblcm::rollout_batch* msg);

/// The rl::RolloutBatch a STATUS_OK message carries, after checking everything the learner relies
/// on: `expected_steps` steps of obs_dim / act_dim, every size field equal to its array and to
/// the shape, flags that are valid step ends (terminated wins; the last step always ends a
/// segment), final_steps exactly the truncated steps in order, every value finite, episode
/// lengths positive. Returns nullopt with the first problem in *error otherwise.
std::optional<rl::RolloutBatch> BatchFromWire(const evblcm::rollout_batch& msg, int expected_steps,
                                              int obs_dim, int act_dim, std::string* error);

}  // namespace evb::workers
