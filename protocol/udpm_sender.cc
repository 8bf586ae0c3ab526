#include "protocol/udpm_sender.h"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::protocol {

namespace {

constexpr uint32_t kMagicShort = 0x4c433032;  // "LC02"
constexpr uint32_t kMagicLong = 0x4c433033;   // "LC03"
constexpr size_t kMaxChannel = 63;            // LCM_MAX_CHANNEL_NAME_LENGTH
constexpr size_t kMaxFragments = 65535;

void PutBe32(uint32_t v, uint8_t* p) {
  p[0] = static_cast<uint8_t>(v >> 24);
  p[1] = static_cast<uint8_t>(v >> 16);
  p[2] = static_cast<uint8_t>(v >> 8);
  p[3] = static_cast<uint8_t>(v);
}
void PutBe16(uint16_t v, uint8_t* p) {
  p[0] = static_cast<uint8_t>(v >> 8);
  p[1] = static_cast<uint8_t>(v);
}

// sends the iovecs as one datagram; false when the kernel did not take all of it
bool SendDatagram(int fd, const sockaddr_in& to, iovec* parts, size_t count, size_t bytes) {
  msghdr m{};
  m.msg_name = const_cast<sockaddr_in*>(&to);
  m.msg_namelen = sizeof to;
  m.msg_iov = parts;
  m.msg_iovlen = count;
  ssize_t sent;
  do {
    sent = sendmsg(fd, &m, 0);
  } while (sent < 0 && errno == EINTR);
  return sent == static_cast<ssize_t>(bytes);
}

}  // namespace

UdpmSender::UdpmSender(const std::string& url) {
  std::string group;
  int port = 0;
  SplitUdpmGroupPort(url, "a udpm sender", &group, &port);
  in_addr address{};
  EVB_THROW_UNLESS(inet_pton(AF_INET, group.c_str(), &address) == 1 && IN_MULTICAST(ntohl(address.s_addr)),
                   "the udpm URL '" << url << "' names no IPv4 multicast group");
  int ttl = 0;  // LCM's default
  if (const std::string t = UrlOption(url, "ttl"); !t.empty()) {
    char* rest = nullptr;
    const long v = std::strtol(t.c_str(), &rest, 10);
    EVB_THROW_UNLESS(*rest == '\0' && v >= 0 && v <= 255,
                     "the udpm URL '" << url << "' has ttl '" << t << "'; it must be in [0, 255]");
    ttl = static_cast<int>(v);
  }
  destination_.sin_family = AF_INET;
  destination_.sin_addr = address;
  destination_.sin_port = htons(static_cast<uint16_t>(port));
  // a route to the group, as LCM's join needs one: connecting a UDP socket looks it up
  const int probe = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  EVB_THROW_UNLESS(probe >= 0, "cannot open a UDP socket for '" << url << "': " << std::strerror(errno));
  const bool routed =
      connect(probe, reinterpret_cast<const sockaddr*>(&destination_), sizeof destination_) == 0;
  const int route_error = errno;
  close(probe);
  EVB_THROW_UNLESS(routed, "cannot send to " << url << ": " << std::strerror(route_error)
                                             << " (no multicast route? ip route add 224.0.0.0/4 dev lo)");
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  EVB_THROW_UNLESS(fd_ >= 0, "cannot open a UDP socket for '" << url << "': " << std::strerror(errno));
  const unsigned char ttl_byte = static_cast<unsigned char>(ttl), loop = 1;
  if (setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl_byte, sizeof ttl_byte) != 0 ||
      setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0) {
    const int error = errno;
    close(fd_);
    EVB_THROW_UNLESS(
        false, "cannot set the multicast TTL and loopback for '" << url << "': " << std::strerror(error));
  }
}

UdpmSender::~UdpmSender() {
  if (fd_ >= 0) close(fd_);
}

int UdpmSender::Publish(const std::string& channel, const void* data, size_t size) {
  if (channel.empty() || channel.size() > kMaxChannel) return -1;
  const auto* payload = static_cast<const uint8_t*>(data);
  const size_t body = channel.size() + 1 + size;  // channel, NUL, payload
  const size_t fragments = body <= kShortMax ? 1 : (body + kFragmentPayload - 1) / kFragmentPayload;
  if (body > kShortMax && (fragments > kMaxFragments || size > UINT32_MAX)) return -1;
  static const uint8_t kNul = 0;
  std::lock_guard<std::mutex> lock(mutex_);
  const uint32_t sequence = sequence_++;
  if (body <= kShortMax) {
    uint8_t header[8];
    PutBe32(kMagicShort, header);
    PutBe32(sequence, header + 4);
    iovec parts[4] = {{header, sizeof header},
                      {const_cast<char*>(channel.data()), channel.size()},
                      {const_cast<uint8_t*>(&kNul), 1},
                      {const_cast<uint8_t*>(payload), size}};
    return SendDatagram(fd_, destination_, parts, size > 0 ? 4 : 3, sizeof header + body) ? 0 : -1;
  }
  // fragment 0 carries the channel and its NUL, then the payload's first bytes; each later one
  // kFragmentPayload bytes of payload at its offset
  size_t offset = 0;
  for (size_t k = 0; k < fragments; ++k) {
    uint8_t header[20];
    const size_t room = k == 0 ? kFragmentPayload - channel.size() - 1 : kFragmentPayload;
    const size_t n = std::min(room, size - offset);
    PutBe32(kMagicLong, header);
    PutBe32(sequence, header + 4);
    PutBe32(static_cast<uint32_t>(size), header + 8);
    PutBe32(static_cast<uint32_t>(offset), header + 12);
    PutBe16(static_cast<uint16_t>(k), header + 16);
    PutBe16(static_cast<uint16_t>(fragments), header + 18);
    iovec parts[4];
    size_t count = 0, bytes = sizeof header;
    parts[count++] = {header, sizeof header};
    if (k == 0) {
      parts[count++] = {const_cast<char*>(channel.data()), channel.size()};
      parts[count++] = {const_cast<uint8_t*>(&kNul), 1};
      bytes += channel.size() + 1;
    }
    parts[count++] = {const_cast<uint8_t*>(payload + offset), n};
    bytes += n;
    if (!SendDatagram(fd_, destination_, parts, count, bytes)) return -1;
    offset += n;
  }
  return 0;
}

}  // namespace evb::protocol
