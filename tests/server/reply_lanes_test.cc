// ReplyLanes: a send socket per client reply port (and group), at most max_lanes of them (the
// least recently used closed first), and every reply on the shared instance for port 0 or a
// non-udpm URL; a reply with a group goes to that group and no other.
#include "server/reply_lanes.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/base/check.h"
#include "protocol/publisher.h"
#include "tests/support/group_listener.h"

namespace evb::server {
namespace {

evblcm::reward_reply Reply() {
  evblcm::reward_reply r{};
  r.client_id.assign(1, 'c');  // not = "c": GCC 12's false -Wrestrict once inlined here
  return r;
}

TEST(ReplyLanesTest, KeepsAtMostMaxLanesAndReopensAnEvictedOne) {
  // host-only ports of this test's own range (ports of UDP tests: 20000-28000)
  const int base = 27000 + static_cast<int>(::getpid() % 200) * 4;
  const std::string url = "udpm://239.255.76.67:" + std::to_string(base) + "?ttl=0";
  const auto shared = protocol::OpenPublisher(url);
  ReplyLanes lanes(*shared, url, {}, 2);
  ASSERT_TRUE(lanes.enabled());
  bool fell_back = true;
  for (const int port : {base + 1, base + 2, base + 3}) {
    EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), port, "", &fell_back), 0) << port;
    EXPECT_FALSE(fell_back);
  }
  EXPECT_EQ(lanes.lanes(), 2);  // base + 1 was the least recently used: closed
  EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), base + 1, "", &fell_back), 0);
  EXPECT_EQ(lanes.lanes(), 2);
  // port 0: the shared instance, no lane
  EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), 0, "", &fell_back), 0);
  EXPECT_EQ(lanes.lanes(), 2);
  EXPECT_THROW(ReplyLanes(*shared, url, {}, 0), InputError);
}

TEST(ReplyLanesTest, AReplyWithAGroupGoesToThatGroupAndNoOther) {
  const int base = 27000 + static_cast<int>(::getpid() % 200) * 4;
  const std::string url = "udpm://239.255.76.67:" + std::to_string(base) + "?ttl=0";
  const auto shared = protocol::OpenPublisher(url);
  ReplyLanes lanes(*shared, url, {}, 4);
  const int port = base + 2;
  testing_support::GroupListener host_group("239.255.77.9", port), url_group("239.255.76.67", port);
  if (!host_group.ok() || !url_group.ok()) GTEST_SKIP() << "no multicast membership on this host";
  bool fell_back = true;
  ASSERT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), port, "239.255.77.9", &fell_back), 0);
  EXPECT_FALSE(fell_back);
  EXPECT_EQ(host_group.Count(200), 1);
  EXPECT_EQ(url_group.Count(50), 0) << "a reply for 239.255.77.9 reached the reply URL's group";
  // the same port without a group: the reply URL's group, on a lane of its own
  ASSERT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), port, "", &fell_back), 0);
  EXPECT_EQ(url_group.Count(200), 1);
  EXPECT_EQ(host_group.Count(50), 0);
  EXPECT_EQ(lanes.lanes(), 2);
}

TEST(ReplyLanesTest, AnotherProviderSendsEveryReplyOnTheSharedInstance) {
  const auto bus = std::make_shared<lcm::LCM>("memq://");
  lcm::LCM& memq = *bus;
  protocol::Publisher shared(bus);
  ReplyLanes lanes(shared, "memq://", {}, 4);
  EXPECT_FALSE(lanes.enabled());
  int got = 0;
  auto* sub = memq.subscribeFunction(
      "EVB_REWARD_REPLY_c", +[](const lcm::ReceiveBuffer*, const std::string&, int* n) { ++*n; }, &got);
  bool fell_back = true;
  EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), 40123, "", &fell_back), 0);
  EXPECT_FALSE(fell_back);
  while (memq.handleTimeout(0) > 0) {
  }
  EXPECT_EQ(got, 1);
  EXPECT_EQ(lanes.lanes(), 0);
  memq.unsubscribe(sub);
}

}  // namespace
}  // namespace evb::server
