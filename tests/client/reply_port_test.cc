// A reply port the client picks itself: a port taken between the kernel calling it free and the
// receiver binding it (by a socket that does not share ports) is skipped for another one.
#include "client/reply_port.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::client {
namespace {

// a UDP socket on a kernel-chosen port without SO_REUSEADDR: no receiver can share that port
struct TakenPort {
  int fd = -1;
  int port = 0;
  TakenPort() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_ANY);
    socklen_t len = sizeof a;
    if (fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
      port = ntohs(a.sin_port);
  }
  ~TakenPort() {
    if (fd >= 0) ::close(fd);
  }
};

std::string UrlOf(int port) { return "udpm://239.255.93.12:" + std::to_string(port) + "?ttl=0"; }

TEST(ReplyPortTest, APortTakenBeforeItIsBoundIsSkippedForAnother) {
  TakenPort taken;
  ASSERT_GT(taken.port, 0);
  // a receiver cannot share the taken port (else this test shows nothing)
  EXPECT_THROW(protocol::UdpmReceiver(UrlOf(taken.port), 1 << 16), InputError);
  std::vector<int> offered;
  const auto pick = [&] {
    offered.push_back(offered.empty() ? taken.port : protocol::FreeUdpPort());
    return offered.back();
  };
  int port = 0;
  std::unique_ptr<protocol::UdpmReceiver> r;
  try {
    r = OpenReceiverOnFreePort(pick, UrlOf, {}, 1 << 16, &port);
  } catch (const InputError& e) {
    GTEST_SKIP() << "no UDP multicast receive here: " << e.what();
  }
  ASSERT_EQ(offered.size(), 2u);
  EXPECT_EQ(port, offered[1]);
  EXPECT_NE(port, taken.port);
  EXPECT_EQ(r->port(), port);
}

// the reply URL's own port and the server's request port (both free on this host, as the
// request port is on a worker host in another network) are passed over for a third
TEST(ReplyPortTest, TheReplyUrlsPortAndTheServersRequestPortAreNeverUsed) {
  const int url_port = protocol::FreeUdpPort(), request_port = url_port + 1;
  std::vector<int> offered;
  const auto pick = [&] {
    const size_t k = offered.size();
    offered.push_back(k == 0 ? url_port : k == 1 ? request_port : protocol::FreeUdpPort());
    return offered.back();
  };
  int port = 0;
  try {
    auto r = OpenReceiverOnFreePort(pick, UrlOf, {url_port, request_port}, 1 << 16, &port);
  } catch (const InputError& e) {
    GTEST_SKIP() << "no UDP multicast receive here: " << e.what();
  }
  ASSERT_EQ(offered.size(), 3u);
  EXPECT_NE(port, url_port);
  EXPECT_NE(port, request_port);
  EXPECT_EQ(port, offered[2]);
}

TEST(ReplyPortTest, NoPortAfterEveryAttemptIsAnErrorNamingTheAttemptsAndTheUrl) {
  TakenPort taken;
  ASSERT_GT(taken.port, 0);
  int calls = 0, port = 0;
  const auto pick = [&] {
    ++calls;
    return taken.port;
  };
  try {
    OpenReceiverOnFreePort(pick, UrlOf, {}, 1 << 16, &port, 3);
    FAIL() << "opened a receiver on a taken port";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("3 attempts"), std::string::npos) << what;
    EXPECT_NE(what.find(std::to_string(taken.port)), std::string::npos) << what;
  }
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(port, 0);
}

}  // namespace
}  // namespace evb::client
