#include "protocol/udpm_receiver.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::protocol {

namespace {
// the SCM_TIMESTAMPNS of a received datagram's control messages, in ns since the epoch; 0: none
int64_t ReceiptTime(const msghdr& h) {
  for (const cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr;
       c = CMSG_NXTHDR(const_cast<msghdr*>(&h), const_cast<cmsghdr*>(c))) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS &&
        c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec t;
      std::memcpy(&t, CMSG_DATA(c), sizeof t);
      return int64_t{t.tv_sec} * 1000000000 + t.tv_nsec;
    }
  }
  return 0;
}

[[noreturn]] void Fail(const std::string& url, const char* step) {
  throw InputError("cannot receive on " + url + ": " + step + " failed: " + std::strerror(errno));
}
}  // namespace

UdpmReceiver::UdpmReceiver(const std::string& url, size_t max_message_bytes)
    : assembler_(max_message_bytes),
      buffers_(kBatch * kDatagram),
      from_(kBatch),
      control_(kBatch * kControl) {
  std::string group;
  SplitUdpmGroupPort(url, "a direct receiver", &group, &port_);
  const std::string problem = MulticastGroupProblem(group);
  EVB_THROW_UNLESS(problem.empty(), "udpm URL " << url << ": " << problem);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) Fail(url, "socket");
  try {
    const int one = 1;
    if (::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0) Fail(url, "SO_REUSEADDR");
    // receipt timestamps are a measurement, not a need: without them arrival_unix_ns() is 0
    (void)::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
    const int64_t asked = RequestedRecvBufBytes(url);
    if (asked > 0) {
      const int size = static_cast<int>(std::min<int64_t>(asked, 1 << 30));
      if (::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &size, sizeof size) != 0) Fail(url, "SO_RCVBUF");
    }
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    addr.sin_port = htons(static_cast<uint16_t>(port_));
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) Fail(url, "bind");
    ip_mreq m{};
    ::inet_pton(AF_INET, group.c_str(), &m.imr_multiaddr);
    m.imr_interface.s_addr = htonl(INADDR_ANY);
    if (::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof m) != 0) Fail(url, "IP_ADD_MEMBERSHIP");
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

UdpmReceiver::~UdpmReceiver() {
  if (fd_ >= 0) ::close(fd_);
}

int64_t UdpmReceiver::receive_buffer_bytes() const {
  int size = 0;
  socklen_t len = sizeof size;
  return ::getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &size, &len) == 0 ? size : 0;
}

int UdpmReceiver::Drain(const LcmReassembler::Deliver& deliver) {
  static_assert(kControl >= CMSG_SPACE(sizeof(timespec)), "room for a receipt timestamp");
  int total = 0;
  for (;;) {
    mmsghdr msgs[kBatch];
    iovec iov[kBatch];
    std::memset(msgs, 0, sizeof msgs);
    for (int i = 0; i < kBatch; ++i) {
      iov[i].iov_base = buffers_.data() + static_cast<size_t>(i) * kDatagram;
      iov[i].iov_len = kDatagram;
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_name = &from_[i];
      msgs[i].msg_hdr.msg_namelen = sizeof(sockaddr_in);
      msgs[i].msg_hdr.msg_control = control_.data() + static_cast<size_t>(i) * kControl;
      msgs[i].msg_hdr.msg_controllen = kControl;
    }
    const int got = ::recvmmsg(fd_, msgs, kBatch, MSG_DONTWAIT, nullptr);
    if (got <= 0) return total;  // EAGAIN (nothing queued) or an error: poll tells again
    for (int i = 0; i < got; ++i) {
      const sockaddr_in& a = from_[i];
      const uint64_t sender = (uint64_t{a.sin_addr.s_addr} << 16) | a.sin_port;
      arrival_ns_ = ReceiptTime(msgs[i].msg_hdr);
      assembler_.Add(static_cast<const uint8_t*>(iov[i].iov_base), msgs[i].msg_len, sender, deliver);
    }
    arrival_ns_ = 0;
    total += got;
    if (got < kBatch) return total;
  }
}

int64_t UnixNanosNow() {
  timespec t{};
  ::clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

int64_t SocketWaitNanos(int64_t arrival_unix_ns, int64_t now_unix_ns) {
  if (arrival_unix_ns == 0) return 0;
  const int64_t wait = now_unix_ns - arrival_unix_ns;
  return wait < 0 || wait > 1000000000 ? 0 : wait;
}

}  // namespace evb::protocol
