// The authentication envelope: round trip, tampering anywhere, another key, the replay window,
// replays, and key files.
#include "protocol/auth.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <string>

#include "core/base/check.h"
#include "evblcm/policy_update.hpp"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "evblcm/rollout_batch.hpp"
#include "evblcm/server_status.hpp"
#include "tests/support/scratch_dir.h"

namespace evb::protocol {
namespace {

const std::string kKeyA(32, 'a');
const std::string kKeyB = std::string(31, 'a') + "b";
constexpr int64_t kNow = 1'700'000'000'000'000;

std::vector<uint8_t> Message() {
  std::vector<uint8_t> m(100);
  for (size_t i = 0; i < m.size(); ++i) m[i] = static_cast<uint8_t>(i * 7);
  return m;
}

AuthError OpenWith(AuthVerifier& v, const std::vector<uint8_t>& sealed, int64_t now,
                   std::vector<uint8_t>* out) {
  const uint8_t* message = nullptr;
  size_t size = 0;
  const AuthError e = v.Open(sealed.data(), sealed.size(), now, &message, &size);
  if (e == AuthError::kNone && out != nullptr) out->assign(message, message + size);
  return e;
}

TEST(AuthTest, ASealedMessageOpensToItself) {
  const AuthKey key = AuthKey::FromBytes(kKeyA);
  const auto m = Message();
  const auto sealed = Seal(key, m.data(), m.size(), kNow, 42);
  EXPECT_EQ(sealed.size(), kAuthHeaderBytes + m.size() + kAuthMacBytes);
  AuthVerifier v(key, std::chrono::milliseconds(10000));
  std::vector<uint8_t> opened;
  ASSERT_EQ(OpenWith(v, sealed, kNow + 5000, &opened), AuthError::kNone);
  EXPECT_EQ(opened, m);
}

TEST(AuthTest, FlippingAnyBitIsRefused) {
  const AuthKey key = AuthKey::FromBytes(kKeyA);
  const auto m = Message();
  const auto sealed = Seal(key, m.data(), m.size(), kNow, 1);
  for (size_t i = 0; i < sealed.size(); ++i) {
    auto bad = sealed;
    bad[i] ^= 0x01;
    AuthVerifier v(key, std::chrono::milliseconds(10000));
    const AuthError e = OpenWith(v, bad, kNow, nullptr);
    // the magic and version: not an envelope; the key id: another key; anything else: forged
    const AuthError want = i < 5 ? AuthError::kNotSealed : i < 13 ? AuthError::kOtherKey : AuthError::kForged;
    ASSERT_EQ(e, want) << "byte " << i;
  }
  AuthVerifier v(key, std::chrono::milliseconds(10000));
  auto truncated = sealed;
  truncated.pop_back();
  EXPECT_EQ(OpenWith(v, truncated, kNow, nullptr), AuthError::kForged);
  EXPECT_EQ(OpenWith(v, m, kNow, nullptr), AuthError::kNotSealed);  // a plain message
}

TEST(AuthTest, AnotherKeyIsNamedAsSuch) {
  const auto m = Message();
  const auto sealed = Seal(AuthKey::FromBytes(kKeyB), m.data(), m.size(), kNow, 1);
  AuthVerifier v(AuthKey::FromBytes(kKeyA), std::chrono::milliseconds(10000));
  EXPECT_EQ(OpenWith(v, sealed, kNow, nullptr), AuthError::kOtherKey);
  EXPECT_NE(AuthKey::FromBytes(kKeyA).IdHex(), AuthKey::FromBytes(kKeyB).IdHex());
  EXPECT_EQ(AuthKey::FromBytes(kKeyA).IdHex().size(), 16u);
}

TEST(AuthTest, OutsideTheWindowIsStaleAndASecondCopyIsAReplay) {
  const AuthKey key = AuthKey::FromBytes(kKeyA);
  const auto m = Message();
  AuthVerifier v(key, std::chrono::milliseconds(10000));
  const auto sealed = Seal(key, m.data(), m.size(), kNow, 7);
  EXPECT_EQ(OpenWith(v, sealed, kNow + 10'000'001, nullptr), AuthError::kStale);
  EXPECT_EQ(OpenWith(v, sealed, kNow - 10'000'001, nullptr), AuthError::kStale);
  EXPECT_EQ(OpenWith(v, sealed, kNow + 9'000'000, nullptr), AuthError::kNone);
  EXPECT_EQ(OpenWith(v, sealed, kNow + 9'500'000, nullptr), AuthError::kReplayed);
  // the same message sealed again (a retry: new time, new nonce) is not a replay
  const auto again = Seal(key, m.data(), m.size(), kNow + 1, 8);
  EXPECT_EQ(OpenWith(v, again, kNow + 9'600'000, nullptr), AuthError::kNone);
}

TEST(AuthTest, TheReplayMemoryHoldsOnlyTheWindow) {
  const AuthKey key = AuthKey::FromBytes(kKeyA);
  const auto m = Message();
  AuthVerifier v(key, std::chrono::milliseconds(1000));
  for (int k = 0; k < 1000; ++k) {
    const auto sealed = Seal(key, m.data(), m.size(), kNow + k * 10'000, static_cast<uint64_t>(k));
    ASSERT_EQ(OpenWith(v, sealed, kNow + k * 10'000, nullptr), AuthError::kNone);
    ASSERT_LE(v.remembered(), 102u) << "one message per 10 ms, a 1 s window";
  }
  // an old copy comes back after the window: stale, not accepted
  const auto old = Seal(key, m.data(), m.size(), kNow, 0);
  EXPECT_EQ(OpenWith(v, old, kNow + 10'000'000, nullptr), AuthError::kStale);
}

template <typename T>
std::vector<uint8_t> Encoded() {
  T message{};
  std::vector<uint8_t> bytes(static_cast<size_t>(message.getEncodedSize()));
  EXPECT_EQ(message.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  return bytes;
}

TEST(AuthTest, AReceiverWithoutAKeyNamesAnEnvelopeAndPassesEverythingElse) {
  const auto m = Message();
  const auto sealed = Seal(AuthKey::FromBytes(kKeyA), m.data(), m.size(), kNow, 3);
  const uint8_t* bytes = sealed.data();
  size_t size = sealed.size();
  EXPECT_EQ(OpenIfKeyed(nullptr, &bytes, &size), AuthError::kNoKey);
  EXPECT_STREQ(AuthErrorName(AuthError::kNoKey), "sealed_but_no_key");
  // a truncated envelope is not one: it goes on to the decoder, which refuses it
  bytes = sealed.data();
  size = kAuthHeaderBytes + kAuthMacBytes - 1;
  EXPECT_EQ(OpenIfKeyed(nullptr, &bytes, &size), AuthError::kNone);
  EXPECT_EQ(bytes, sealed.data());
  // every LCM message of the project starts with its fingerprint, never like an envelope
  for (const auto& plain :
       {Encoded<evblcm::reward_request>(), Encoded<evblcm::reward_reply>(), Encoded<evblcm::policy_update>(),
        Encoded<evblcm::rollout_batch>(), Encoded<evblcm::server_status>(), m}) {
    bytes = plain.data();
    size = plain.size();
    EXPECT_FALSE(LooksSealed(bytes, size));
    EXPECT_EQ(OpenIfKeyed(nullptr, &bytes, &size), AuthError::kNone);
    EXPECT_EQ(bytes, plain.data());  // left as it was
    EXPECT_EQ(size, plain.size());
  }
  // with a key an envelope opens as usual (sealed now: OpenIfKeyed reads the wall clock)
  AuthVerifier v(AuthKey::FromBytes(kKeyA), std::chrono::milliseconds(10000));
  const auto fresh = Seal(AuthKey::FromBytes(kKeyA), m.data(), m.size(), AuthNowMicros(), 4);
  bytes = fresh.data();
  size = fresh.size();
  ASSERT_EQ(OpenIfKeyed(&v, &bytes, &size), AuthError::kNone);
  EXPECT_EQ(std::vector<uint8_t>(bytes, bytes + size), m);
}

TEST(AuthTest, KeyFilesMustBeLongAndPrivate) {
  const testing_support::ScratchDir scratch("auth_test_");
  const std::string dir = scratch.path();
  const std::string good = dir + "auth_test_good.key", open = dir + "auth_test_open.key",
                    shrt = dir + "auth_test_short.key";
  std::ofstream(good) << kKeyA << "\n";
  std::ofstream(open) << kKeyA;
  std::ofstream(shrt) << "short";
  ::chmod(good.c_str(), 0600);
  ::chmod(open.c_str(), 0644);
  ::chmod(shrt.c_str(), 0600);
  EXPECT_EQ(AuthKey::FromFile(good).IdHex(), AuthKey::FromBytes(kKeyA).IdHex());  // newline dropped
  try {
    AuthKey::FromFile(open);
    FAIL() << "a world-readable key was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("chmod 600"), std::string::npos) << e.what();
  }
  EXPECT_THROW(AuthKey::FromFile(shrt), InputError);
  EXPECT_THROW(AuthKey::FromFile(dir + "auth_test_missing.key"), InputError);
  EXPECT_THROW(AuthKey::FromBytes("x"), InputError);
}

}  // namespace
}  // namespace evb::protocol
