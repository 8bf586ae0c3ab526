// UdpmSender: its datagrams are LCM 1.3.1's own for the same message but for the sequence
// number (a short message, one of exactly the short limit, and fragmented ones), LCM's receiver
// and the direct reassembler take them whole, and a channel LCM could not carry is refused.
// Host-only multicast (ttl=0) on group 239.255.93.8, ports 43924-43926 (nothing else uses them).
#include "protocol/udpm_sender.h"

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/base/check.h"
#include "protocol/lcm_datagrams.h"
#include "tests/support/group_listener.h"

namespace evb::protocol {
namespace {

const std::string kGroup = "239.255.93.8";
std::string Url(int port) { return "udpm://" + kGroup + ":" + std::to_string(port) + "?ttl=0"; }

std::vector<uint8_t> Bytes(size_t n, uint32_t seed) {
  std::mt19937 gen(seed);
  std::vector<uint8_t> v(n);
  for (auto& b : v) b = static_cast<uint8_t>(gen());
  return v;
}

// the datagrams with their sequence numbers (bytes 4-7 of either header) zeroed
std::vector<std::vector<uint8_t>> WithoutSequence(std::vector<std::vector<uint8_t>> datagrams) {
  for (auto& d : datagrams)
    if (d.size() >= 8) std::fill(d.begin() + 4, d.begin() + 8, 0);
  return datagrams;
}

TEST(UdpmSenderTest, ItsDatagramsAreLcmsOwnButTheSequenceNumber) {
  const int port = 43924;
  testing_support::GroupListener listener(kGroup, port);
  if (!listener.ok()) GTEST_SKIP() << "no multicast membership on this host";
  lcm::LCM lcm(Url(port));
  ASSERT_TRUE(lcm.good());
  UdpmSender sender(Url(port));
  const std::string channel = "EVB_SENDER_TEST";
  // empty, short, exactly the short limit, one past it (two fragments), and 300 KB (5 fragments)
  const size_t limit = UdpmSender::kShortMax - channel.size() - 1;
  for (const size_t size : {size_t{0}, size_t{100}, limit, limit + 1, size_t{300000}}) {
    const std::vector<uint8_t> message = Bytes(size, static_cast<uint32_t>(size + 1));
    ASSERT_EQ(lcm.publish(channel, message.data(), static_cast<unsigned>(message.size())), 0);
    const auto theirs = listener.Take(200);
    ASSERT_EQ(sender.Publish(channel, message.data(), message.size()), 0);
    const auto ours = listener.Take(200);
    ASSERT_FALSE(theirs.empty()) << size;
    EXPECT_EQ(ours.size(), theirs.size()) << size << " bytes";
    EXPECT_EQ(WithoutSequence(ours), WithoutSequence(theirs)) << size << " bytes";
  }
}

TEST(UdpmSenderTest, LcmsReceiverAndTheReassemblerTakeItsMessagesWhole) {
  const int port = 43925;
  testing_support::GroupListener listener(kGroup, port);
  if (!listener.ok()) GTEST_SKIP() << "no multicast membership on this host";
  lcm::LCM subscriber(Url(port) + "&recv_buf_size=4194304");  // room for the 7 fragments
  ASSERT_TRUE(subscriber.good());
  std::vector<std::vector<uint8_t>> got;
  auto keep = [](const lcm::ReceiveBuffer* b, const std::string&, std::vector<std::vector<uint8_t>>* out) {
    const auto* p = static_cast<const uint8_t*>(b->data);
    out->emplace_back(p, p + b->data_size);
  };
  ASSERT_NE(subscriber.subscribeFunction("EVB_SENDER_TEST", +keep, &got), nullptr);
  UdpmSender sender(Url(port));
  const std::vector<uint8_t> big = Bytes(458000, 7), small = Bytes(40, 8);
  // LCM sets its receive socket up on subscribe; resend until the first arrives
  for (int attempt = 0; attempt < 50 && got.empty(); ++attempt) {
    ASSERT_EQ(sender.Publish("EVB_SENDER_TEST", small.data(), small.size()), 0);
    subscriber.handleTimeout(20);
  }
  ASSERT_FALSE(got.empty());
  listener.Take(50);
  got.clear();
  ASSERT_EQ(sender.Publish("EVB_SENDER_TEST", big.data(), big.size()), 0);
  for (int k = 0; k < 50 && got.empty(); ++k) subscriber.handleTimeout(20);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], big);
  // the same datagrams through the server's reassembler
  LcmReassembler reassembler(1 << 20);
  std::vector<uint8_t> whole;
  for (const auto& d : listener.Take(200))
    reassembler.Add(d.data(), d.size(), 1, [&](std::string_view channel, const uint8_t* data, size_t size) {
      EXPECT_EQ(channel, "EVB_SENDER_TEST");
      whole.assign(data, data + size);
    });
  EXPECT_EQ(whole, big);
  EXPECT_EQ(reassembler.counters().messages, 1);
  EXPECT_EQ(reassembler.counters().malformed, 0);
}

TEST(UdpmSenderTest, ChannelsLcmCannotCarryAreRefused) {
  UdpmSender sender(Url(43926));
  EXPECT_EQ(sender.Publish("", "x", 1), -1);
  EXPECT_EQ(sender.Publish(std::string(64, 'c'), "x", 1), -1);
  EXPECT_EQ(sender.Publish(std::string(63, 'c'), "x", 1), 0);
  EXPECT_THROW(UdpmSender("udpm://239.255.93.8:43926?ttl=256"), InputError);
  EXPECT_THROW(UdpmSender("memq://"), InputError);
}

}  // namespace
}  // namespace evb::protocol
