#pragma once

#include <netinet/in.h>

#include <cstdint>
#include <string>
#include <vector>

#include "protocol/lcm_datagrams.h"

namespace evb::protocol {

/// A UDP socket on a udpm URL's multicast group and port, read by the thread that handles the
/// messages (LcmReassembler parses LCM's datagrams), with no LCM receive thread and notify pipe
/// between (protocol/lcm_datagrams.h says what that saves). It binds and joins as LCM's own
/// receive socket does (SO_REUSEADDR, so LCM instances and other receivers share the port; the
/// URL's recv_buf_size as SO_RCVBUF), asks the kernel to timestamp each datagram's receipt
/// (SO_TIMESTAMPNS), and reads non-blocking with recvmmsg, many datagrams a
/// system call. A receiver only receives: publish through an lcm::LCM (or protocol/publisher.h's
/// OpenPublisher).
///
/// Threading: one thread reads (Drain); fd() and the accessors from any thread.
class UdpmReceiver {
 public:
  /// Opens the socket for url (udpm://GROUP:PORT?...); throws InputError naming the URL and the
  /// failing step. max_message_bytes bounds reassembly.
  UdpmReceiver(const std::string& url, size_t max_message_bytes);
  ~UdpmReceiver();
  UdpmReceiver(const UdpmReceiver&) = delete;
  UdpmReceiver& operator=(const UdpmReceiver&) = delete;

  /// The socket, for poll (POLLIN).
  int fd() const { return fd_; }
  int port() const { return port_; }
  /// SO_RCVBUF as getsockopt reports it.
  int64_t receive_buffer_bytes() const;

  /// Reads every datagram queued now and delivers each whole message; returns the datagrams read
  /// (0: none was queued).
  int Drain(const LcmReassembler::Deliver& deliver);

  const LcmReassembler::Counters& counters() const { return assembler_.counters(); }

  /// Inside a Drain's deliver: when the datagram that completed the message reached the socket,
  /// the kernel's receive timestamp (SO_TIMESTAMPNS, CLOCK_REALTIME nanoseconds since the epoch);
  /// 0 when the kernel gave none, and 0 outside a Drain. Read it (on the thread that drains) to
  /// count the time a message waited in the socket.
  int64_t arrival_unix_ns() const { return arrival_ns_; }

 private:
  static constexpr int kBatch = 16;            // datagrams a recvmmsg
  static constexpr size_t kDatagram = 65536;   // the largest UDP payload, rounded up
  static constexpr size_t kControl = 64;       // a datagram's control messages: its timestamp

  int fd_ = -1;
  int port_ = 0;
  LcmReassembler assembler_;
  std::vector<uint8_t> buffers_;  // kBatch x kDatagram
  std::vector<sockaddr_in> from_;
  std::vector<char> control_;  // kBatch control buffers, each room for one timestamp
  int64_t arrival_ns_ = 0;
};

/// CLOCK_REALTIME in nanoseconds since the epoch: the clock of arrival_unix_ns().
int64_t UnixNanosNow();

/// How long a message received at `arrival_unix_ns` (UdpmReceiver::arrival_unix_ns()) had waited
/// in its socket when it was read at `now_unix_ns`, in nanoseconds; 0 when the arrival is unknown
/// (0) or the difference is not a plausible wait (negative, or over a second: the realtime clock
/// was stepped between the two).
int64_t SocketWaitNanos(int64_t arrival_unix_ns, int64_t now_unix_ns);

}  // namespace evb::protocol
