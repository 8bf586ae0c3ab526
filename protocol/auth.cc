#include "protocol/auth.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/sha.h>
#include <sys/stat.h>

#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "core/base/check.h"

namespace evb::protocol {

namespace {

constexpr uint8_t kMagic[4] = {'E', 'V', 'B', 'A'};
constexpr uint8_t kVersion = 1;
constexpr size_t kMinKeyBytes = 32;

void PutBigEndian(uint64_t v, uint8_t* out) {
  for (int k = 0; k < 8; ++k) out[k] = static_cast<uint8_t>(v >> (56 - 8 * k));
}
uint64_t GetBigEndian(const uint8_t* in) {
  uint64_t v = 0;
  for (int k = 0; k < 8; ++k) v = (v << 8) | in[k];
  return v;
}

}  // namespace

AuthKey AuthKey::FromBytes(const std::string& bytes) {
  EVB_THROW_UNLESS(bytes.size() >= kMinKeyBytes,
                   "an authentication key needs at least " << kMinKeyBytes << " bytes, got " << bytes.size());
  AuthKey k;
  k.key_ = bytes;
  uint8_t digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), digest);
  std::memcpy(k.id_.data(), digest, k.id_.size());
  return k;
}

AuthKey AuthKey::FromFile(const std::string& path) {
  struct stat st;
  EVB_THROW_UNLESS(::stat(path.c_str(), &st) == 0,
                   "cannot read the key file " << path << ": " << std::strerror(errno));
  EVB_THROW_UNLESS((st.st_mode & 077) == 0, "the key file " << path
                                                            << " is readable or writable by group or others "
                                                               "(mode "
                                                            << std::oct << (st.st_mode & 0777) << std::dec
                                                            << "); chmod 600 it");
  std::ifstream in(path, std::ios::binary);
  EVB_THROW_UNLESS(in, "cannot read the key file " << path);
  std::ostringstream s;
  s << in.rdbuf();
  std::string bytes = s.str();
  if (!bytes.empty() && bytes.back() == '\n') bytes.pop_back();
  EVB_THROW_UNLESS(bytes.size() >= kMinKeyBytes,
                   "the key file " << path << " holds " << bytes.size() << " bytes; a key needs at least "
                                   << kMinKeyBytes << " (e.g. head -c 32 /dev/urandom | base64 > " << path
                                   << ")");
  return FromBytes(bytes);
}

std::string AuthKey::IdHex() const {
  static const char* digits = "0123456789abcdef";
  std::string hex;
  for (uint8_t b : id_) {
    hex += digits[b >> 4];
    hex += digits[b & 15];
  }
  return hex;
}

std::array<uint8_t, 32> AuthKey::Mac(const uint8_t* data, size_t size) const {
  std::array<uint8_t, 32> mac{};
  unsigned int length = 0;
  HMAC(EVP_sha256(), key_.data(), static_cast<int>(key_.size()), data, size, mac.data(), &length);
  return mac;
}

const char* AuthErrorName(AuthError error) {
  switch (error) {
    case AuthError::kNone:
      return "ok";
    case AuthError::kNotSealed:
      return "not_authenticated";
    case AuthError::kOtherKey:
      return "other_key";
    case AuthError::kForged:
      return "forged";
    case AuthError::kStale:
      return "stale";
    case AuthError::kReplayed:
      return "replayed";
    case AuthError::kNoKey:
      return "sealed_but_no_key";
  }
  return "unknown";
}

const char* AuthErrorHint(AuthError error) {
  return error == AuthError::kNoKey
             ? "; hint: the sender has a key, start this process with the same --auth-key-file"
             : "";
}

std::vector<uint8_t> Seal(const AuthKey& key, const uint8_t* message, size_t size, int64_t now_us,
                          uint64_t nonce) {
  std::vector<uint8_t> out(kAuthHeaderBytes + size + kAuthMacBytes);
  std::memcpy(out.data(), kMagic, 4);
  out[4] = kVersion;
  std::memcpy(out.data() + 5, key.id().data(), 8);
  PutBigEndian(static_cast<uint64_t>(now_us), out.data() + 13);
  PutBigEndian(nonce, out.data() + 21);
  if (size > 0) std::memcpy(out.data() + kAuthHeaderBytes, message, size);
  const auto mac = key.Mac(out.data(), kAuthHeaderBytes + size);
  std::memcpy(out.data() + kAuthHeaderBytes + size, mac.data(), kAuthMacBytes);
  return out;
}

AuthVerifier::AuthVerifier(AuthKey key, std::chrono::milliseconds window)
    : key_(std::move(key)), window_(window) {
  EVB_THROW_UNLESS(window.count() > 0, "the replay window must be positive");
}

AuthError AuthVerifier::Open(const uint8_t* bytes, size_t size, int64_t now_us, const uint8_t** message,
                             size_t* message_size) {
  if (!LooksSealed(bytes, size)) return AuthError::kNotSealed;
  if (std::memcmp(bytes + 5, key_.id().data(), 8) != 0) return AuthError::kOtherKey;
  const size_t body = size - kAuthMacBytes;
  const auto mac = key_.Mac(bytes, body);
  if (CRYPTO_memcmp(mac.data(), bytes + body, kAuthMacBytes) != 0) return AuthError::kForged;
  const auto sent = static_cast<int64_t>(GetBigEndian(bytes + 13));
  const int64_t window_us = window_.count() * 1000;
  if (sent < now_us - window_us || sent > now_us + window_us) return AuthError::kStale;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // forget what fell out of the window, then remember this one
    while (!expiry_.empty() && expiry_.front().first < now_us - window_us) {
      seen_.erase(expiry_.front().second);
      expiry_.pop_front();
    }
    std::string id(reinterpret_cast<const char*>(bytes + body), kAuthMacBytes);
    if (!seen_.insert(id).second) return AuthError::kReplayed;
    expiry_.emplace_back(sent, std::move(id));
  }
  *message = bytes + kAuthHeaderBytes;
  *message_size = body - kAuthHeaderBytes;
  return AuthError::kNone;
}

size_t AuthVerifier::remembered() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return seen_.size();
}

AuthSealer::AuthSealer(AuthKey key)
    : key_(std::move(key)), next_nonce_(std::random_device{}() * 0x9E3779B97F4A7C15ULL) {}

std::vector<uint8_t> AuthSealer::Seal(const uint8_t* message, size_t size, int64_t now_us) {
  uint64_t nonce;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    nonce = next_nonce_++;
  }
  return protocol::Seal(key_, message, size, now_us, nonce);
}

int64_t AuthNowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool LooksSealed(const uint8_t* bytes, size_t size) {
  return size >= kAuthHeaderBytes + kAuthMacBytes && std::memcmp(bytes, kMagic, 4) == 0 &&
         bytes[4] == kVersion;
}

AuthError OpenIfKeyed(AuthVerifier* verifier, const uint8_t** bytes, size_t* size) {
  if (verifier == nullptr) return LooksSealed(*bytes, *size) ? AuthError::kNoKey : AuthError::kNone;
  return verifier->Open(*bytes, *size, AuthNowMicros(), bytes, size);
}

}  // namespace evb::protocol
