#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_set>
#include <vector>

namespace evb::protocol {

/// Optional message authentication for multi-host use (docs/security.md). With a shared key, every
/// request and reply travels in an envelope:
///
///     "EVBA" | version 1 | key id (8) | send time, us (8, big-endian) | nonce (8) | message | HMAC (32)
///
/// where the HMAC is HMAC-SHA256 with the key over everything before it, the key id is the first
/// 8 bytes of SHA-256(key) (so a receiver with another key says so, instead of "forged"), and the
/// message is the LCM-encoded request or reply, unchanged (its request id, client id and send
/// time are inside it, so covered). A receiver accepts an envelope only when the HMAC checks, its
/// send time is within the replay window of the receiver's clock, and its HMAC was not seen
/// before within that window.
class AuthKey {
 public:
  /// Reads a key file: at least 32 bytes of key material (the whole file, a trailing newline
  /// removed). Throws InputError naming the file when it cannot be read, is shorter, or can be
  /// read or written by group or others (chmod 600).
  static AuthKey FromFile(const std::string& path);
  /// A key from bytes (tests); InputError when shorter than 32 bytes.
  static AuthKey FromBytes(const std::string& bytes);

  const std::array<uint8_t, 8>& id() const { return id_; }
  /// The key id as 16 hex digits (logs).
  std::string IdHex() const;
  /// HMAC-SHA256 of data.
  std::array<uint8_t, 32> Mac(const uint8_t* data, size_t size) const;

 private:
  std::string key_;
  std::array<uint8_t, 8> id_{};
};

/// Why an envelope was refused.
enum class AuthError : uint8_t {
  kNone = 0,
  kNotSealed,  ///< no envelope (an unauthenticated sender), or too short
  kOtherKey,   ///< sealed with another key
  kForged,     ///< the HMAC does not check
  kStale,      ///< send time outside the replay window
  kReplayed,   ///< seen before within the window
  kNoKey,      ///< sealed, but the receiver has no key (it was started without --auth-key-file)
};
const char* AuthErrorName(AuthError error);
/// What to do about it, for a log line: for kNoKey "; hint: ..." (the sender has a key, this
/// process none), otherwise empty.
const char* AuthErrorHint(AuthError error);

inline constexpr size_t kAuthHeaderBytes = 4 + 1 + 8 + 8 + 8;
inline constexpr size_t kAuthMacBytes = 32;

/// The envelope around message, stamped with now_us and nonce.
std::vector<uint8_t> Seal(const AuthKey& key, const uint8_t* message, size_t size, int64_t now_us,
                          uint64_t nonce);

/// Checks envelopes: HMAC, window, replays. Thread-safe.
class AuthVerifier {
 public:
  AuthVerifier(AuthKey key, std::chrono::milliseconds window);
  /// On success returns kNone and points *message / *size at the message inside bytes.
  AuthError Open(const uint8_t* bytes, size_t size, int64_t now_us, const uint8_t** message,
                 size_t* message_size);
  const AuthKey& key() const { return key_; }
  std::chrono::milliseconds window() const { return window_; }
  /// Envelopes remembered for replay detection (those sent within the window).
  size_t remembered() const;

 private:
  AuthKey key_;
  std::chrono::milliseconds window_;
  mutable std::mutex mutex_;
  std::unordered_set<std::string> seen_;
  std::deque<std::pair<int64_t, std::string>> expiry_;  // (send time, mac) in arrival order
};

/// True when bytes start like an envelope (magic, version, room for header and HMAC). An
/// LCM-encoded message starts with its type's 8-byte fingerprint instead.
bool LooksSealed(const uint8_t* bytes, size_t size);

/// With a verifier, opens the envelope in *bytes / *size in place at the current time (AuthNowMicros)
/// and returns why it was refused, or kNone. Without one (authentication off) leaves them and
/// returns kNone, or kNoKey for an envelope: a keyed sender talking to a receiver that has no key,
/// which is named as such instead of surfacing as an undecodable message.
AuthError OpenIfKeyed(AuthVerifier* verifier, const uint8_t** bytes, size_t* size);

/// Seals with a key and a per-process random nonce sequence; thread-safe.
class AuthSealer {
 public:
  explicit AuthSealer(AuthKey key);
  std::vector<uint8_t> Seal(const uint8_t* message, size_t size, int64_t now_us);
  const AuthKey& key() const { return key_; }

 private:
  AuthKey key_;
  std::mutex mutex_;
  uint64_t next_nonce_;
};

/// Wall-clock microseconds (the envelope's clock: hosts must agree within the window, e.g. NTP).
int64_t AuthNowMicros();

}  // namespace evb::protocol
