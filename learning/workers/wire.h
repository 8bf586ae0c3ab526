#pragma once

#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <optional>
#include <string>
#include <vector>

#include "evblcm/policy_update.hpp"
#include "evblcm/rollout_batch.hpp"
#include "protocol/auth.h"
#include "learning/rl/rollout.h"

namespace evb::workers {

/// Largest policy_update or rollout_batch accepted (LCM itself takes up to 256 MB).
inline constexpr int64_t kMaxMessageBytes = int64_t{64} << 20;

/// Decodes a policy_update / rollout_batch from an LCM payload. The layout is walked first
/// (type fingerprint; every length field non-negative and within the bytes left; under
/// kMaxMessageBytes), so lcm-gen's decode never sizes an array from a lying length field, and
/// the decode must consume the whole buffer. Returns nullopt with the reason in *error otherwise.
std::optional<evblcm::policy_update> DecodePolicyUpdate(const void* data, int64_t size, std::string* error);
std::optional<evblcm::rollout_batch> DecodeRolloutBatch(const void* data, int64_t size, std::string* error);

/// lcm-gen's encoding of a message, hash included.
template <typename Message>
std::vector<uint8_t> Encode(const Message& message) {
  std::vector<uint8_t> bytes(static_cast<size_t>(message.getEncodedSize()));
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

/// Publishes an encoded message on channel: as it is, or with a sealer sealed now in the
/// authentication envelope (protocol/auth.h), so every publication, a resend too, is a new one.
void PublishEncoded(lcm::LCM& lcm, const std::string& channel, const std::vector<uint8_t>& encoded,
                    protocol::AuthSealer* sealer);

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
