#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "evblcm/policy_update.hpp"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "evblcm/reward_request_v1.hpp"
#include "evblcm/reward_request_v2.hpp"
#include "evblcm/reward_request_v3.hpp"
#include "evblcm/reward_request_v4.hpp"
#include "evblcm/rollout_batch.hpp"
#include "evblcm/server_status.hpp"

namespace evb::protocol {

/// The default cap of every message type: replies and status messages (a reply of the server's
/// 65536-row cap is about 1 MB), policy updates and rollout batches (LCM itself takes up to
/// 256 MB); the server's request cap is its RequestLimits::max_bytes, this by default.
inline constexpr int64_t kMaxMessageBytes = int64_t{64} << 20;

/// The checked decoders of every wire type (checked_decode.h): the layout of untrusted bytes is
/// walked first (type fingerprint; every length field non-negative and within the bytes left;
/// under the cap), so lcm-gen's decode never sizes an array from a lying length field, and the
/// decode must consume the whole buffer. Each returns nullopt with the reason in *error
/// otherwise.
std::optional<evblcm::reward_request> DecodeRequest(const void* data, int64_t size, int64_t max_bytes,
                                                    std::string* error);
std::optional<evblcm::reward_reply> DecodeReply(const void* data, int64_t size, std::string* error);
std::optional<evblcm::server_status> DecodeStatus(const void* data, int64_t size, std::string* error);
std::optional<evblcm::policy_update> DecodePolicyUpdate(const void* data, int64_t size, std::string* error);
std::optional<evblcm::rollout_batch> DecodeRolloutBatch(const void* data, int64_t size, std::string* error);

/// The checked decoder of Message with a cap (the channels' entry point): one of the above.
template <typename Message>
std::optional<Message> Decode(const void* data, int64_t size, int64_t max_bytes, std::string* error);
/// A reward_request of version 5, or of version 4 (reward_request_v4's fingerprint: an older
/// client) with float64 rows, or of version 3 (reward_request_v3's) with no reply_group too, or of version 2 (reward_request_v2's) with reply_port 0 too, or
/// of version 1 (reward_request_v1's) with reply_port 0, priority 0 (bulk) and no group.
template <>
std::optional<evblcm::reward_request> Decode<evblcm::reward_request>(const void* data, int64_t size,
                                                                     int64_t max_bytes, std::string* error);

}  // namespace evb::protocol
