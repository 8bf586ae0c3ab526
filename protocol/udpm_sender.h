#pragma once

#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>

namespace evb::protocol {

/// Publishes on a udpm URL in LCM 1.3.1's datagram format (protocol/lcm_datagrams.h has it) from
/// a UDP socket of its own that never joins the URL's group.
///
/// An lcm::LCM instance joins its group on its send socket when it is created, even when it only
/// publishes; protocol/publisher.h used to drop that membership right after, but the host's IGMP
/// join had gone out by then, and a snooping switch forwarded the group to the host until the
/// leave (30-40 ms at a Linux bridge, docs/scaling.md): a worker host took the shard's requests
/// for that long at every client's start, a server host a worker host's replies at every new
/// reply lane. Sending needs no membership, so this sender never has one.
///
/// The datagrams are LCM's own, byte for byte but the sequence number (LCM numbers its
/// instance's messages, this its own): a message whose channel, NUL and payload fit 65499 bytes
/// goes in one "LC02" datagram, a larger one in "LC03" fragments of 65487 bytes after their
/// header, the channel and its NUL at the start of fragment 0. So LCM's receivers and
/// protocol/udpm_receiver.h take them as they take LCM's. The TTL is the URL's `ttl` (LCM's
/// default 0: the host only); multicast loopback is on, as LCM has it, so subscribers on this
/// host receive.
///
/// Threading: Publish from any thread (one message's fragments go out together, under a lock).
class UdpmSender {
 public:
  /// Opens a sender for url (udpm://GROUP:PORT?ttl=N...; other options are the receivers').
  /// Throws InputError naming the URL when it is not a udpm URL with a multicast group and a port,
  /// or the socket cannot be set up.
  explicit UdpmSender(const std::string& url);
  ~UdpmSender();
  UdpmSender(const UdpmSender&) = delete;
  UdpmSender& operator=(const UdpmSender&) = delete;

  /// Sends one message on channel; 0 when every datagram went to the kernel, -1 when one did not
  /// or the message cannot be framed (a channel of 0 or over 63 bytes, over 65535 fragments), as
  /// lcm::LCM::publish returns.
  int Publish(const std::string& channel, const void* data, size_t size);

  /// LCM 1.3.1's framing: the most channel + NUL + payload bytes in one short datagram, and the
  /// bytes after a fragment's header.
  static constexpr size_t kShortMax = 65499;
  static constexpr size_t kFragmentPayload = 65487;

 private:
  int fd_ = -1;
  sockaddr_in destination_{};
  std::mutex mutex_;
  uint32_t sequence_ = 0;  // under mutex_
};

}  // namespace evb::protocol
