// OpenPublisher: on a udpm URL a sender whose host never joins the group (an lcm::LCM instance
// joins it on its send socket), whose messages still reach subscribers on the host; on memq an
// LCM instance; a URL it cannot send to refused with a reason. Host-only multicast (ttl=0) on
// group 239.255.93.7, port 43920, which nothing else in the tests uses, so /proc/net/igmp shows
// this test's memberships only.
#include "protocol/publisher.h"

#include <gtest/gtest.h>

#include <string>

#include "core/base/check.h"

namespace evb::protocol {
namespace {

const std::string kGroup = "239.255.93.7";
const std::string kUrl = "udpm://" + kGroup + ":43920?ttl=0";

void Keep(const lcm::ReceiveBuffer* buffer, const std::string&, std::string* out) {
  out->assign(static_cast<const char*>(buffer->data), buffer->data_size);
}

TEST(PublisherTest, APlainLcmInstanceJoinsItsGroupAPublisherNever) {
  ASSERT_FALSE(HostJoinedGroup(kGroup));
  {
    lcm::LCM plain(kUrl);
    ASSERT_TRUE(plain.good());
    EXPECT_TRUE(HostJoinedGroup(kGroup));  // what the per-host layout must avoid
  }
  EXPECT_FALSE(HostJoinedGroup(kGroup));
  const auto publisher = OpenPublisher(kUrl);
  EXPECT_EQ(publisher->lcm(), nullptr);  // its own sender, not an LCM instance
  EXPECT_EQ(publisher->Publish("EVB_PUBLISHER_TEST", "x", 1), 0);
  EXPECT_FALSE(HostJoinedGroup(kGroup));
}

TEST(PublisherTest, APublishersMessagesReachASubscriberOnTheHost) {
  const auto publisher = OpenPublisher(kUrl);
  lcm::LCM subscriber(kUrl);
  ASSERT_TRUE(subscriber.good());
  std::string got;
  auto* sub = subscriber.subscribeFunction("EVB_PUBLISHER_TEST", Keep, &got);
  ASSERT_NE(sub, nullptr);
  const std::string message = "sent without membership";
  // the subscriber's receive socket is set up by subscribe; resend until it arrives (ttl=0, one host)
  for (int attempt = 0; attempt < 50 && got.empty(); ++attempt) {
    ASSERT_EQ(publisher->Publish("EVB_PUBLISHER_TEST", message.data(), message.size()), 0);
    subscriber.handleTimeout(20);
  }
  EXPECT_EQ(got, message);
  EXPECT_TRUE(HostJoinedGroup(kGroup));  // the subscriber's own receive socket joined
}

TEST(PublisherTest, MemqIsAnLcmInstanceAndBadUrlsAreRefusedByName) {
  const auto memq = OpenPublisher("memq://");
  ASSERT_NE(memq->lcm(), nullptr);
  std::string got;
  memq->lcm()->subscribeFunction("EVB_PUBLISHER_TEST", Keep, &got);
  ASSERT_EQ(memq->Publish("EVB_PUBLISHER_TEST", "bus", 3), 0);
  memq->lcm()->handleTimeout(100);
  EXPECT_EQ(got, "bus");
  for (const std::string url :
       {"udpm://10.1.2.3:7667", "udpm://239.255.93.7", "udpm://239.255.93.7:7667?ttl=x", "nosuch://"}) {
    try {
      OpenPublisher(url);
      ADD_FAILURE() << url << " was opened";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(url), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(HostJoinedGroup("not an address"));
}

}  // namespace
}  // namespace evb::protocol
