// ReplyLanes: a send socket per client reply port (and group), at most max_lanes of them (the
// least recently used closed first), and every reply on the shared instance for port 0 or a
// non-udpm URL; a reply with a group goes to that group and no other.
#include "server/reply_lanes.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "core/base/check.h"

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
  lcm::LCM shared(url);
  ASSERT_TRUE(shared.good());
  ReplyLanes lanes(shared, url, {}, 2);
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
  EXPECT_THROW(ReplyLanes(shared, url, {}, 0), InputError);
}

// a socket on (group, port) that receives that group's datagrams only: IP_MULTICAST_ALL off
// (Linux otherwise delivers every group any socket of the host joined to every socket on the port)
class GroupListener {
 public:
  GroupListener(const std::string& group, int port) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    const int one = 1, zero = 0;
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEPORT, &one, sizeof(one));
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    ip_mreq mreq{};
    ::inet_pton(AF_INET, group.c_str(), &mreq.imr_multiaddr);
    mreq.imr_interface.s_addr = htonl(INADDR_ANY);
    ok_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0 &&
          ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_ALL, &zero, sizeof(zero)) == 0 &&
          ::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof(mreq)) == 0;
  }
  ~GroupListener() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return ok_; }
  // datagrams that arrive within wait_ms of the last
  int Count(int wait_ms) {
    int n = 0;
    char buf[65536];
    pollfd p{fd_, POLLIN, 0};
    while (::poll(&p, 1, wait_ms) > 0 && ::recv(fd_, buf, sizeof(buf), 0) > 0) ++n;
    return n;
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

TEST(ReplyLanesTest, AReplyWithAGroupGoesToThatGroupAndNoOther) {
  const int base = 27000 + static_cast<int>(::getpid() % 200) * 4;
  const std::string url = "udpm://239.255.76.67:" + std::to_string(base) + "?ttl=0";
  lcm::LCM shared(url);
  ASSERT_TRUE(shared.good());
  ReplyLanes lanes(shared, url, {}, 4);
  const int port = base + 2;
  GroupListener host_group("239.255.77.9", port), url_group("239.255.76.67", port);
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
  lcm::LCM memq("memq://");
  ReplyLanes lanes(memq, "memq://", {}, 4);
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
