// What server and clients agree on: URL resolution, the reply-port rule, client ids.
#include "protocol/endpoints.h"

#include <stdlib.h>

#include <set>

#include <gtest/gtest.h>

#include "core/base/check.h"

namespace evb::protocol {
namespace {

TEST(EndpointsTest, TheFlagWinsThenTheEnvironmentThenTheDefault) {
  ::unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(ResolveLcmUrl(""), kDefaultLcmUrl);
  ::setenv("LCM_DEFAULT_URL", "udpm://239.255.76.70:9000?ttl=0", 1);
  EXPECT_EQ(ResolveLcmUrl(""), "udpm://239.255.76.70:9000?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(ResolveLcmUrl("memq://"), "memq://");
  ::setenv("LCM_DEFAULT_URL", "", 1);  // set but empty: as if absent
  EXPECT_EQ(ResolveLcmUrl(""), kDefaultLcmUrl);
  ::unsetenv("LCM_DEFAULT_URL");
}

TEST(EndpointsTest, AUdpmUrlWithoutAReceiveBufferGetsTheDefaultOne) {
  EXPECT_EQ(ResolveLcmUrl("udpm://239.255.76.67:7667?ttl=1"), "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=4194304");
  EXPECT_EQ(ResolveLcmUrl("udpm://239.255.76.67:7667"), "udpm://239.255.76.67:7667?recv_buf_size=4194304");
  // a size the user chose is kept, small or large
  EXPECT_EQ(ResolveLcmUrl("udpm://239.255.76.67:7667?recv_buf_size=65536&ttl=1"),
            "udpm://239.255.76.67:7667?recv_buf_size=65536&ttl=1");
  EXPECT_EQ(WithDefaultUrlOptions("memq://"), "memq://");
  EXPECT_EQ(RequestedRecvBufBytes("udpm://239.255.76.67:7667?ttl=1&recv_buf_size=8388608"), 8388608);
  EXPECT_EQ(RequestedRecvBufBytes("udpm://239.255.76.67:7667?ttl=1"), 0);
  EXPECT_EQ(RequestedRecvBufBytes("memq://"), 0);
  // the reply URL keeps it
  EXPECT_EQ(ReplyUrlFor(ResolveLcmUrl("udpm://239.255.76.67:7667?ttl=1")),
            "udpm://239.255.76.67:7668?ttl=1&recv_buf_size=4194304");
}

TEST(EndpointsTest, RepliesGoToTheNextPort) {
  EXPECT_EQ(ReplyUrlFor("udpm://239.255.76.67:7667?ttl=0"), "udpm://239.255.76.67:7668?ttl=0");
  EXPECT_EQ(ReplyUrlFor("udpm://239.255.76.67:17000"), "udpm://239.255.76.67:17001");
  EXPECT_EQ(ReplyUrlFor(kDefaultLcmUrl), "udpm://239.255.76.67:7668?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(ReplyUrlFor("memq://"), "memq://");
  EXPECT_THROW(ReplyUrlFor("udpm://239.255.76.67"), InputError);
  EXPECT_THROW(ReplyUrlFor("udpm://239.255.76.67:x?ttl=0"), InputError);
  EXPECT_THROW(ReplyUrlFor("udpm://239.255.76.67:65535"), InputError);  // no port above it
}

TEST(EndpointsTest, AReplyLaneUrlTakesTheGroupAndPortAndKeepsTheOptions) {
  const std::string url = "udpm://239.255.76.67:7668?ttl=0&recv_buf_size=4194304";
  EXPECT_EQ(UdpmUrlWith(url, "239.255.77.3", 41000), "udpm://239.255.77.3:41000?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(UdpmUrlWith(url, "", 41000), "udpm://239.255.76.67:41000?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(UdpmUrlWith(url, "239.255.77.3", 0), "udpm://239.255.77.3:7668?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(UdpmUrlWith("udpm://239.255.76.67:7668", "239.1.2.3", 9), "udpm://239.1.2.3:9");
  EXPECT_EQ(UdpmUrlWith("memq://", "239.1.2.3", 9), "memq://");
  EXPECT_THROW(UdpmUrlWith("udpm://239.255.76.67", "239.1.2.3", 9), InputError);
}

TEST(EndpointsTest, AReplyGroupMustBeAMulticastAddressOutsideTheLinkLocalBlock) {
  for (const char* good : {"239.255.77.3", "224.0.1.1", "239.255.255.255"})
    EXPECT_EQ(MulticastGroupProblem(good), "") << good;
  EXPECT_NE(MulticastGroupProblem("10.1.2.3").find("not a multicast address"), std::string::npos);
  EXPECT_NE(MulticastGroupProblem("240.0.0.1").find("not a multicast address"), std::string::npos);
  EXPECT_NE(MulticastGroupProblem("224.0.0.251").find("link-local"), std::string::npos);
  for (const char* bad : {"", "239.255.77", "239.255.77.300", "host.example", "239.255.77.3 "})
    EXPECT_NE(MulticastGroupProblem(bad).find("not an IPv4 address"), std::string::npos) << "'" << bad << "'";
}

TEST(EndpointsTest, ClientIdsNameAChannelAndDifferPerCall) {
  EXPECT_TRUE(ValidClientId("worker-3_a"));
  EXPECT_FALSE(ValidClientId(""));
  EXPECT_FALSE(ValidClientId("has space"));
  EXPECT_FALSE(ValidClientId("dot.ted"));
  EXPECT_FALSE(ValidClientId(std::string(41, 'a')));
  EXPECT_TRUE(ValidClientId(std::string(40, 'a')));
  std::set<std::string> ids;
  for (int i = 0; i < 50; ++i) {
    const std::string id = MakeClientId("evb");
    EXPECT_TRUE(ValidClientId(id)) << id;
    EXPECT_EQ(id.rfind("evb-", 0), 0u) << id;
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 50u);
  EXPECT_TRUE(ValidClientId(MakeClientId(std::string(60, 'w'))));  // a long prefix is cut
  EXPECT_THROW(MakeClientId("bad prefix"), InputError);
  // the longest reply channel stays within LCM's 63 characters
  EXPECT_LE(kMaxReplyPrefixLength + kMaxClientIdLength, 63);
}

}  // namespace
}  // namespace evb::protocol
