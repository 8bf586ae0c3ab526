// The receive buffer a process really got on a UDP port, found through /proc, and the warning
// when it cannot hold the largest message.
#include "protocol/udp_buffers.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

namespace evb::protocol {
namespace {

// a UDP socket bound to an ephemeral port with the receive buffer asked for
struct BoundSocket {
  explicit BoundSocket(int rcvbuf) {
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    addr.sin_port = 0;
    bound = bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
    socklen_t len = sizeof addr;
    getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    port = ntohs(addr.sin_port);
    socklen_t vlen = sizeof kernel;
    getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &kernel, &vlen);
  }
  ~BoundSocket() { close(fd); }
  int fd = -1, port = 0, kernel = 0;
  bool bound = false;
};

TEST(UdpBuffersTest, FindsTheBufferOfTheSocketBoundToAPort) {
  BoundSocket s(65536);
  if (!s.bound) GTEST_SKIP() << "cannot bind a UDP socket here";
  const auto found = BoundUdpReceiveBuffer(s.port);
  ASSERT_TRUE(found.has_value()) << "port " << s.port;
  EXPECT_EQ(*found, s.kernel);  // what getsockopt on the socket itself says (twice the request on Linux)
  EXPECT_GE(*found, 65536);
}

TEST(UdpBuffersTest, NoSocketOnAPortIsNotAnAnswer) {
  int free_port = 0;
  {
    BoundSocket s(65536);
    if (!s.bound) GTEST_SKIP() << "cannot bind a UDP socket here";
    free_port = s.port;
  }
  EXPECT_FALSE(BoundUdpReceiveBuffer(free_port).has_value());
  EXPECT_FALSE(BoundUdpReceiveBuffer(0).has_value());
}

TEST(UdpBuffersTest, PortsOfUrls) {
  EXPECT_EQ(UdpmPort("udpm://239.255.76.67:7667?ttl=0"), 7667);
  EXPECT_EQ(UdpmPort("udpm://239.255.76.67:17000"), 17000);
  EXPECT_EQ(UdpmPort("memq://"), 0);
}

TEST(UdpBuffersTest, TheWarningNamesBothSizesAndBothFixes) {
  // the kernel's default 208 KB buffer and a 750 KB request (4096 Hopper rows)
  const std::string w = ReceiveBufferWarning("reward_server", "udpm://239.255.76.67:7667?ttl=1", 212992, 754000);
  EXPECT_NE(w.find("212992"), std::string::npos) << w;
  EXPECT_NE(w.find("754000"), std::string::npos) << w;
  EXPECT_NE(w.find("recv_buf_size="), std::string::npos) << w;
  EXPECT_NE(w.find("net.core.rmem_max"), std::string::npos) << w;
  // 4 MB asked for (8 MB reported) holds it
  EXPECT_EQ(ReceiveBufferWarning("reward_server", "u", 8388608, 754000), "");
  EXPECT_EQ(LargestMessageFor(8388608), 4194304 - 65536);
  EXPECT_EQ(LargestMessageFor(1000), 0);
}

}  // namespace
}  // namespace evb::protocol
