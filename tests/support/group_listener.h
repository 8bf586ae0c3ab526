#pragma once
// A socket on (group, port) that receives that group's datagrams only, for tests that check
// where datagrams go.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <string>
#include <vector>

namespace evb::testing_support {

/// IP_MULTICAST_ALL is off: Linux otherwise delivers every group any socket of the host joined
/// to every socket on the port.
class GroupListener {
 public:
  GroupListener(const std::string& group, int port) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    const int one = 1, zero = 0;
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEPORT, &one, sizeof(one));
    const int buffer = 8 << 20;  // a burst of fragments
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof(buffer));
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
  GroupListener(const GroupListener&) = delete;
  GroupListener& operator=(const GroupListener&) = delete;

  bool ok() const { return ok_; }
  /// The datagrams that arrive within wait_ms of the last.
  std::vector<std::vector<uint8_t>> Take(int wait_ms) {
    std::vector<std::vector<uint8_t>> got;
    std::vector<uint8_t> buf(65536);
    pollfd p{fd_, POLLIN, 0};
    while (::poll(&p, 1, wait_ms) > 0) {
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
      if (n <= 0) break;
      got.emplace_back(buf.begin(), buf.begin() + n);
    }
    return got;
  }
  /// How many datagrams arrive within wait_ms of the last.
  int Count(int wait_ms) { return static_cast<int>(Take(wait_ms).size()); }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

}  // namespace evb::testing_support
