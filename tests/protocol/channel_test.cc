// protocol::Channel over memq://: typed publish and receive, sealed and unsealed, every way a
// message is refused (wrong key, no key, unsealed to a keyed end, replayed, truncated, trailing
// bytes, lying size fields, another type, over the cap), each counted by kind and reported to the
// hook, and handlers or hooks that throw stopped at the channel instead of unwinding into LCM.
#include "protocol/channel.h"

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "evblcm/reward_reply.hpp"
#include "evblcm/server_status.hpp"
#include "protocol/message_layouts.h"

namespace evb::protocol {
namespace {

using Reply = evblcm::reward_reply;

constexpr const char* kChannel = "EVB_CHANNEL_TEST";

std::shared_ptr<const AuthKey> Key(char fill) {
  return std::make_shared<const AuthKey>(AuthKey::FromBytes(std::string(32, fill)));
}

ChannelOptions Keyed(std::shared_ptr<const AuthKey> key) {
  ChannelOptions o;
  o.auth_key = std::move(key);
  return o;
}

Reply Sample(int64_t id = 9) {
  Reply r{};
  r.request_id = id;
  r.client_id = "c1";
  r.request_send_utime = 123;
  r.status = Reply::STATUS_OK;
  r.rows = 3;
  r.omega = {1, 2, 3};
  r.reward = {0.5, 0.25, 0.125};
  return r;
}

// a receiving channel that keeps what it is given
class ChannelTest : public ::testing::Test {
 protected:
  void Listen(ChannelOptions options = {}) {
    receiver_ = std::make_unique<Channel<Reply>>(lcm_, kChannel, std::move(options));
    receiver_->Subscribe([this](Reply&& r) { got_.push_back(std::move(r)); },
                         [this](const Rejection& r) { rejected_.push_back(r); });
  }
  // pumps until nothing is queued
  void Pump() {
    while (lcm_.handleTimeout(10) > 0) {
    }
  }

  lcm::LCM lcm_{"memq://"};
  std::unique_ptr<Channel<Reply>> receiver_;
  std::vector<Reply> got_;
  std::vector<Rejection> rejected_;
};

TEST_F(ChannelTest, UnsealedMessagesArriveDecodedAndCounted) {
  Listen();
  Channel<Reply> sender(lcm_, kChannel);
  EXPECT_FALSE(sender.keyed());
  ASSERT_EQ(sender.Publish(Sample(1)), 0);
  ASSERT_EQ(sender.Publish(Sample(2)), 0);
  Pump();
  ASSERT_EQ(got_.size(), 2u);
  EXPECT_EQ(got_[0].request_id, 1);
  EXPECT_EQ(got_[1].request_id, 2);
  EXPECT_EQ(got_[1].reward, Sample().reward);
  EXPECT_TRUE(rejected_.empty());
  const ChannelCounters c = receiver_->counters();
  EXPECT_EQ(c.received, 2);
  EXPECT_EQ(c.delivered, 2);
  EXPECT_EQ(c.auth_rejected + c.decode_errors + c.handler_errors, 0);
}

TEST_F(ChannelTest, SealedMessagesNeedTheSameKey) {
  Listen(Keyed(Key('a')));
  Channel<Reply> same(lcm_, kChannel, Keyed(Key('a')));
  Channel<Reply> other(lcm_, kChannel, Keyed(Key('b')));
  Channel<Reply> none(lcm_, kChannel);
  EXPECT_TRUE(same.keyed());
  same.Publish(Sample(1));
  other.Publish(Sample(2));
  none.Publish(Sample(3));
  Pump();
  ASSERT_EQ(got_.size(), 1u);
  EXPECT_EQ(got_[0].request_id, 1);
  ASSERT_EQ(rejected_.size(), 2u);
  EXPECT_EQ(rejected_[0].kind, RejectKind::kAuth);
  EXPECT_EQ(rejected_[0].auth, AuthError::kOtherKey);
  EXPECT_EQ(rejected_[0].detail, "other_key");
  EXPECT_EQ(rejected_[1].auth, AuthError::kNotSealed);
  EXPECT_EQ(rejected_[1].count, 2);
  EXPECT_EQ(rejected_[1].bytes, static_cast<size_t>(Sample(3).getEncodedSize()));
  const ChannelCounters c = receiver_->counters();
  EXPECT_EQ(c.received, 3);
  EXPECT_EQ(c.delivered, 1);
  EXPECT_EQ(c.auth_rejected, 2);
  EXPECT_EQ(c.sealed_but_no_key, 0);
}

TEST_F(ChannelTest, ASealedMessageToAKeylessEndIsNamedAsSuch) {
  Listen();
  Channel<Reply> keyed(lcm_, kChannel, Keyed(Key('a')));
  keyed.Publish(Sample());
  Pump();
  EXPECT_TRUE(got_.empty());
  ASSERT_EQ(rejected_.size(), 1u);
  EXPECT_EQ(rejected_[0].auth, AuthError::kNoKey);
  EXPECT_NE(rejected_[0].detail.find("sealed_but_no_key"), std::string::npos) << rejected_[0].detail;
  EXPECT_NE(rejected_[0].detail.find("--auth-key-file"), std::string::npos) << rejected_[0].detail;
  EXPECT_EQ(receiver_->counters().sealed_but_no_key, 1);
  EXPECT_EQ(receiver_->counters().auth_rejected, 1);
  EXPECT_EQ(receiver_->counters().decode_errors, 0);  // not "undecodable"
}

TEST_F(ChannelTest, AReplayedEnvelopeIsRefusedAndAResealedOneIsNot) {
  Listen(Keyed(Key('a')));
  AuthSealer sealer(*Key('a'));
  const std::vector<uint8_t> encoded = Encode(Sample());
  const std::vector<uint8_t> sealed = sealer.Seal(encoded.data(), encoded.size(), AuthNowMicros());
  receiver_->Receive(sealed.data(), sealed.size());
  receiver_->Receive(sealed.data(), sealed.size());
  ASSERT_EQ(rejected_.size(), 1u);
  EXPECT_EQ(rejected_[0].auth, AuthError::kReplayed);
  // the same message published again is sealed afresh
  Channel<Reply> sender(lcm_, kChannel, Keyed(Key('a')));
  sender.PublishEncoded(encoded);
  sender.PublishEncoded(encoded);
  Pump();
  EXPECT_EQ(got_.size(), 3u);
}

TEST_F(ChannelTest, BrokenLayoutsAreDecodeErrorsWithTheReason) {
  Listen();
  const std::vector<uint8_t> good = Encode(Sample());
  const auto receive = [&](const std::vector<uint8_t>& bytes) {
    receiver_->Receive(bytes.data(), bytes.size());
    return rejected_.empty() ? std::string("delivered") : rejected_.back().detail;
  };
  // truncated: every shorter prefix
  for (size_t n = 0; n < good.size(); ++n) {
    std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_NE(receive(cut), "delivered") << n;
  }
  EXPECT_EQ(receiver_->counters().decode_errors, static_cast<int64_t>(good.size()));
  // trailing bytes
  std::vector<uint8_t> longer = good;
  longer.push_back(0);
  EXPECT_NE(receive(longer).find("trailing"), std::string::npos);
  // a size field claiming more rows than the bytes hold (rows is right before the arrays)
  const auto rows_at = LcmFieldOffset<&Reply::rows>(good.data(), good.size());
  ASSERT_TRUE(rows_at);
  for (const int32_t lie : {4, 1 << 30, -1}) {
    std::vector<uint8_t> lying = good;
    ASSERT_TRUE(LcmPatchScalar<&Reply::rows>(&lying, lie));
    const std::string why = receive(lying);
    EXPECT_NE(why.find("malformed reward_reply"), std::string::npos) << lie << ": " << why;
  }
  // fewer rows than the arrays hold: the arrays' bytes are left over
  std::vector<uint8_t> fewer = good;
  ASSERT_TRUE(LcmPatchScalar<&Reply::rows>(&fewer, 2));
  EXPECT_NE(receive(fewer), "delivered");
  // another message type
  evblcm::server_status s{};
  s.num_models = 0;
  EXPECT_NE(receive(Encode(s)).find("not a reward_reply"), std::string::npos);
  EXPECT_TRUE(got_.empty());
  EXPECT_EQ(receiver_->counters().delivered, 0);
  EXPECT_EQ(rejected_.back().kind, RejectKind::kDecode);
  EXPECT_EQ(receiver_->counters().auth_rejected, 0);
}

TEST_F(ChannelTest, TheCapBoundsTheMessageSize) {
  ChannelOptions small;
  small.max_bytes = 40;
  Listen(small);
  Channel<Reply> sender(lcm_, kChannel);
  sender.Publish(Sample());
  Pump();
  EXPECT_TRUE(got_.empty());
  ASSERT_EQ(rejected_.size(), 1u);
  EXPECT_NE(rejected_[0].detail.find("cap of 40"), std::string::npos) << rejected_[0].detail;
}

TEST_F(ChannelTest, AThrowingHandlerIsCountedAndTheChannelGoesOn) {
  Channel<Reply> receiver(lcm_, kChannel);
  int calls = 0;
  receiver.Subscribe(
      [&](Reply&& r) {
        ++calls;
        if (r.request_id == 1) throw std::runtime_error("handler failed on 1");
        if (r.request_id == 2) throw 42;
        got_.push_back(std::move(r));
      },
      [&](const Rejection& r) { rejected_.push_back(r); });
  Channel<Reply> sender(lcm_, kChannel);
  sender.Publish(Sample(1));
  sender.Publish(Sample(2));
  sender.Publish(Sample(3));
  EXPECT_NO_THROW(Pump());  // nothing unwinds through LCM's dispatch
  EXPECT_EQ(calls, 3);
  ASSERT_EQ(got_.size(), 1u);
  EXPECT_EQ(got_[0].request_id, 3);
  ASSERT_EQ(rejected_.size(), 2u);
  EXPECT_EQ(rejected_[0].kind, RejectKind::kHandler);
  EXPECT_EQ(rejected_[0].detail, "handler failed on 1");
  EXPECT_EQ(rejected_[1].kind, RejectKind::kHandler);
  EXPECT_EQ(rejected_[1].count, 2);
  const ChannelCounters c = receiver.counters();
  EXPECT_EQ(c.delivered, 3);
  EXPECT_EQ(c.handler_errors, 2);
  EXPECT_EQ(c.decode_errors, 0);
}

TEST_F(ChannelTest, AThrowingHookIsDroppedAndTheRefusalStillCounted) {
  Channel<Reply> receiver(lcm_, kChannel);
  receiver.Subscribe([&](Reply&& r) { got_.push_back(std::move(r)); },
                     [](const Rejection&) { throw std::runtime_error("hook failed"); });
  const std::vector<uint8_t> junk = {1, 2, 3};
  lcm_.publish(kChannel, junk.data(), static_cast<unsigned>(junk.size()));
  Channel<Reply>(lcm_, kChannel).Publish(Sample());
  EXPECT_NO_THROW(Pump());
  EXPECT_EQ(receiver.counters().decode_errors, 1);
  EXPECT_EQ(receiver.counters().handler_errors, 0);
  EXPECT_EQ(got_.size(), 1u);
}

TEST_F(ChannelTest, PublishingToANamedChannelAndUnsubscribing) {
  Listen();
  Channel<Reply> unnamed(lcm_, "");
  unnamed.Publish(kChannel, Sample(5));
  unnamed.Publish("EVB_SOMEWHERE_ELSE", Sample(6));
  Pump();
  ASSERT_EQ(got_.size(), 1u);
  EXPECT_EQ(got_[0].request_id, 5);
  receiver_->Unsubscribe();
  unnamed.Publish(kChannel, Sample(7));
  Pump();
  EXPECT_EQ(got_.size(), 1u);
  EXPECT_EQ(receiver_->counters().received, 1);
  EXPECT_STREQ(RejectKindName(RejectKind::kDecode), "decode");
}

}  // namespace
}  // namespace evb::protocol
