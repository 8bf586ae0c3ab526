#include "protocol/publisher.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <cstdio>
#include <fstream>

#include "protocol/udp_buffers.h"

namespace evb::protocol {

namespace {

// the group address of a udpm URL ("udpm://GROUP:PORT?..."); false for another provider
bool UdpmGroup(const std::string& url, in_addr* group) {
  const std::string scheme = "udpm://";
  if (url.rfind(scheme, 0) != 0) return false;
  const size_t end = url.find_first_of(":?", scheme.size());
  const std::string address = url.substr(scheme.size(), end == std::string::npos ? std::string::npos : end - scheme.size());
  return inet_pton(AF_INET, address.c_str(), group) == 1;
}

}  // namespace

std::shared_ptr<lcm::LCM> OpenPublisher(const std::string& url) {
  auto lcm = std::make_shared<lcm::LCM>(url);
  in_addr group{};
  if (!lcm->good() || !UdpmGroup(url, &group)) return lcm;
  // every unbound UDP socket of the process, not only the new ones: a descriptor number closed
  // and reused by another thread meanwhile would hide the new send socket from a before/after
  // difference, and no unbound socket needs the membership (only LCM's send sockets have one)
  for (const OwnSocket& socket : OwnSockets()) {
    const int fd = socket.fd;
    int type = 0;
    socklen_t len = sizeof type;
    sockaddr_in bound{};
    socklen_t bound_len = sizeof bound;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_DGRAM) continue;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &bound_len) != 0 || bound.sin_family != AF_INET ||
        bound.sin_port != 0)
      continue;  // a receive socket (bound to its port) keeps its membership
    ip_mreq membership{};
    membership.imr_multiaddr = group;
    membership.imr_interface.s_addr = htonl(INADDR_ANY);
    // fails harmlessly (EADDRNOTAVAIL) on a socket that is not a member of the group
    setsockopt(fd, IPPROTO_IP, IP_DROP_MEMBERSHIP, &membership, sizeof membership);
  }
  return lcm;
}

bool HostJoinedGroup(const std::string& group) {
  in_addr want{};
  if (inet_pton(AF_INET, group.c_str(), &want) != 1) return false;
  // /proc/net/igmp: an interface line, then one indented line per group, its address the
  // in_addr's 32 bits in hex (as stored: network byte order read as a host integer)
  std::ifstream in("/proc/net/igmp");
  std::string line;
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08X", want.s_addr);
  while (std::getline(in, line))
    if (!line.empty() && (line[0] == '\t' || line[0] == ' ') && line.find(hex) != std::string::npos) return true;
  return false;
}

}  // namespace evb::protocol
