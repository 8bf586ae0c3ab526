// ReplyLanes: a send socket per client reply port, at most max_lanes of them (the least recently
// used closed first), and every reply on the shared instance for port 0 or a non-udpm URL.
#include "server/reply_lanes.h"

#include <unistd.h>

#include <gtest/gtest.h>

#include "core/base/check.h"

namespace evb::server {
namespace {

evblcm::reward_reply Reply() {
  evblcm::reward_reply r{};
  r.client_id = "c";
  r.error = "";
  return r;
}

TEST(ReplyLanesTest, KeepsAtMostMaxLanesAndReopensAnEvictedOne) {
  // host-only ports of this test's own range (ports of UDP tests: 20000-28000)
  const int base = 27000 + static_cast<int>(::getpid() % 200) * 4;
  const std::string url = "udpm://239.255.76.67:" + std::to_string(base) + "?ttl=0";
  lcm::LCM shared(url);
  ASSERT_TRUE(shared.good());
  ReplyLanes lanes(shared, url, {}, 2);
  ASSERT_TRUE(lanes.enabled());
  bool fell_back = true;
  for (const int port : {base + 1, base + 2, base + 3}) {
    EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), port, &fell_back), 0) << port;
    EXPECT_FALSE(fell_back);
  }
  EXPECT_EQ(lanes.lanes(), 2);  // base + 1 was the least recently used: closed
  EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), base + 1, &fell_back), 0);
  EXPECT_EQ(lanes.lanes(), 2);
  // port 0: the shared instance, no lane
  EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), 0, &fell_back), 0);
  EXPECT_EQ(lanes.lanes(), 2);
  EXPECT_THROW(ReplyLanes(shared, url, {}, 0), InputError);
}

TEST(ReplyLanesTest, AnotherProviderSendsEveryReplyOnTheSharedInstance) {
  lcm::LCM memq("memq://");
  ReplyLanes lanes(memq, "memq://", {}, 4);
  EXPECT_FALSE(lanes.enabled());
  int got = 0;
  auto* sub = memq.subscribeFunction(
      "EVB_REWARD_REPLY_c", +[](const lcm::ReceiveBuffer*, const std::string&, int* n) { ++*n; }, &got);
  bool fell_back = true;
  EXPECT_EQ(lanes.Publish("EVB_REWARD_REPLY_c", Reply(), 40123, &fell_back), 0);
  EXPECT_FALSE(fell_back);
  while (memq.handleTimeout(0) > 0) {
  }
  EXPECT_EQ(got, 1);
  EXPECT_EQ(lanes.lanes(), 0);
  memq.unsubscribe(sub);
}

}  // namespace
}  // namespace evb::server
