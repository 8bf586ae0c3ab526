#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "protocol/message_layouts.h"

namespace evb::protocol {

/// The big-endian 8-byte type fingerprint lcm-gen writes first.
inline uint64_t LcmFingerprint(const uint8_t* bytes) {
  uint64_t hash = 0;
  for (int i = 0; i < 8; ++i) hash = (hash << 8) | bytes[i];
  return hash;
}

/// Decodes an lcm-gen Message from untrusted bytes: size cap, type fingerprint, the layout walked
/// field by field (LcmLayoutOf: every size field non-negative and its array within the bytes
/// left, nothing allocated), no trailing bytes, then lcm-gen's decode, which must consume the
/// whole buffer. Returns nullopt with the reason in *error otherwise.
template <typename Message>
std::optional<Message> DecodeChecked(const void* data, int64_t size, int64_t max_bytes, std::string* error) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  const std::string type = Message::getTypeName();
  if (size > max_bytes) {
    *error = "message of " + std::to_string(size) + " bytes exceeds the cap of " + std::to_string(max_bytes);
    return std::nullopt;
  }
  if (size < 8 || LcmFingerprint(bytes) != static_cast<uint64_t>(Message::getHash())) {
    *error = "not a " + type + " (type fingerprint differs: another message type, or not LCM-encoded)";
    return std::nullopt;
  }
  LcmLayoutWalker w(bytes, size);
  Message scratch{};
  const char* failed = "";
  if (!w.Skip(8) || !LcmWalk(w, scratch, &failed)) {
    *error = "malformed " + type + ": field " + failed +
             " (or a length field before it) is negative or runs past the " + std::to_string(size) +
             "-byte message";
    return std::nullopt;
  }
  if (w.position() != size) {
    *error = type + " has " + std::to_string(size - w.position()) + " trailing bytes";
    return std::nullopt;
  }
  Message m;
  const int consumed = m.decode(data, 0, static_cast<int>(size));
  if (consumed != size) {
    *error = type + " decode consumed " + std::to_string(consumed) + " of " + std::to_string(size) + " bytes";
    return std::nullopt;
  }
  return m;
}

}  // namespace evb::protocol
