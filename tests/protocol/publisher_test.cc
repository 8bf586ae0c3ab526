// OpenPublisher: an LCM instance that sends on a udpm group without its host joining the group
// (LCM 1.3.1 joins it on every instance's send socket), and still reaches subscribers on the
// host. Host-only multicast (ttl=0) on group 239.255.93.7, port 43920, which nothing else in the
// tests uses, so /proc/net/igmp shows this test's memberships only.
#include "protocol/publisher.h"

#include <gtest/gtest.h>

#include <string>

namespace evb::protocol {
namespace {

const std::string kGroup = "239.255.93.7";
const std::string kUrl = "udpm://" + kGroup + ":43920?ttl=0";

void Keep(const lcm::ReceiveBuffer* buffer, const std::string&, std::string* out) {
  out->assign(static_cast<const char*>(buffer->data), buffer->data_size);
}

TEST(PublisherTest, APlainLcmInstanceJoinsItsGroupAPublisherDoesNot) {
  ASSERT_FALSE(HostJoinedGroup(kGroup));
  {
    lcm::LCM plain(kUrl);
    ASSERT_TRUE(plain.good());
    EXPECT_TRUE(HostJoinedGroup(kGroup));  // what the per-host layout must avoid
  }
  EXPECT_FALSE(HostJoinedGroup(kGroup));
  const auto publisher = OpenPublisher(kUrl);
  ASSERT_TRUE(publisher->good());
  EXPECT_FALSE(HostJoinedGroup(kGroup));
}

TEST(PublisherTest, APublishersMessagesReachASubscriberOnTheHost) {
  const auto publisher = OpenPublisher(kUrl);
  ASSERT_TRUE(publisher->good());
  lcm::LCM subscriber(kUrl);
  ASSERT_TRUE(subscriber.good());
  std::string got;
  auto* sub = subscriber.subscribeFunction("EVB_PUBLISHER_TEST", Keep, &got);
  ASSERT_NE(sub, nullptr);
  const std::string message = "sent without membership";
  // the subscriber's receive socket is set up by subscribe; resend until it arrives (ttl=0, one host)
  for (int attempt = 0; attempt < 50 && got.empty(); ++attempt) {
    ASSERT_EQ(publisher->publish("EVB_PUBLISHER_TEST", message.data(), static_cast<unsigned>(message.size())), 0);
    subscriber.handleTimeout(20);
  }
  EXPECT_EQ(got, message);
  EXPECT_TRUE(HostJoinedGroup(kGroup));  // the subscriber's own receive socket joined
}

TEST(PublisherTest, OtherProvidersAndBadGroupsAreOpenedAsIs) {
  const auto memq = OpenPublisher("memq://");
  EXPECT_TRUE(memq->good());
  EXPECT_FALSE(HostJoinedGroup("not an address"));
}

}  // namespace
}  // namespace evb::protocol
