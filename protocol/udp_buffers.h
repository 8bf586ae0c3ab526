#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace evb::protocol {

/// This process's socket descriptors with their inode numbers (from /proc/self/fd: LCM does not
/// expose its sockets, so this is how the project finds them).
struct OwnSocket {
  int fd = -1;
  std::string inode;
};
std::vector<OwnSocket> OwnSockets();

/// The port of a udpm URL, or 0 for another provider or a URL without one.
int UdpmPort(const std::string& url);

/// SO_RCVBUF of a UDP socket this process has bound to `port`, as getsockopt reports it (Linux
/// reports twice what it lets queue: half is for its own bookkeeping), found through
/// /proc/net/udp{,6} and /proc/self/fd. LCM does not expose its socket, so this is how a server
/// learns the buffer it really got. nullopt when no such socket exists (yet).
std::optional<int64_t> BoundUdpReceiveBuffer(int port);

/// net.core.rmem_max (the kernel's cap on a requested receive buffer), or 0 if unreadable.
int64_t KernelRmemMax();

/// The largest message a receive buffer of `so_rcvbuf` bytes (getsockopt's figure) can hold
/// while its reader is busy: the half the kernel lets queue, less one datagram of slack.
int64_t LargestMessageFor(int64_t so_rcvbuf);

/// Empty when a buffer of `so_rcvbuf` holds a message of `largest` bytes; else a warning that
/// names who, the URL, both sizes, and the fix (the URL's recv_buf_size and net.core.rmem_max).
std::string ReceiveBufferWarning(const std::string& who, const std::string& url, int64_t so_rcvbuf, int64_t largest);

}  // namespace evb::protocol
