#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "evblcm/reward_reply.hpp"
#include "evblcm/server_status.hpp"

namespace evb::protocol {

/// Replies and status messages are at most this large (a reply of the server's 65536-row cap is
/// about 1 MB).
inline constexpr int64_t kMaxReplyBytes = 64 << 20;

/// A reward_reply from untrusted bytes, checked before anything is allocated (checked_decode.h).
/// A client never lets lcm-gen's decode size arrays from a length field it has not checked.
std::optional<evblcm::reward_reply> DecodeReply(const void* data, int64_t size, std::string* error);

/// A server_status from untrusted bytes, checked the same way.
std::optional<evblcm::server_status> DecodeStatus(const void* data, int64_t size, std::string* error);

}  // namespace evb::protocol
