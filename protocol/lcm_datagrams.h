#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <list>
#include <string>
#include <string_view>
#include <vector>

namespace evb::protocol {

/// LCM 1.3.1's udpm datagrams, parsed and put back together by the receiving thread itself.
///
/// An lcm::LCM instance reads its socket on a thread of its own and hands each message to the
/// thread that calls handle() through a pipe: per message a wake-up of that thread, a pipe write,
/// a wake-up of the handler's and a pipe read, on both ends of every request. UdpmReceiver
/// (protocol/udpm_receiver.h) reads the socket in the handling thread instead, and this class is
/// what it does with the bytes. The format (lcm/udpm_util.h of LCM 1.3.1; every field big-endian):
///
///   a short message, one datagram:  "LC02" magic, u32 sequence number, channel, NUL, payload
///   a fragment of a longer one:     "LC03" magic, u32 sequence number, u32 payload size, u32 this
///                                   fragment's offset in the payload, u16 fragment number, u16
///                                   fragments in the message; fragment 0 starts with the channel
///                                   and a NUL, then its part of the payload
///
/// A sender has at most one fragmented message in the making (a fragment of a new sequence
/// number from it drops the old one, as LCM does); fragments may arrive in any order and
/// duplicates are ignored (LCM 1.3.1 drops a message whose fragments arrive out of order).
/// Senders beyond max_senders, or partial messages beyond max_total_bytes in all, evict the
/// message heard from least recently. Anything malformed is counted and dropped, never delivered.
///
/// Threading: one thread (it is the receive path of one socket).
class LcmReassembler {
 public:
  /// Called once per whole message; the bytes live until it returns.
  using Deliver = std::function<void(std::string_view channel, const uint8_t* data, size_t size)>;

  /// Counts of datagrams that were not (or not yet) a message.
  struct Counters {
    int64_t messages = 0;    ///< whole messages delivered
    int64_t malformed = 0;   ///< not an LCM datagram, or inconsistent with itself or its message
    int64_t too_large = 0;   ///< a message larger than max_message_bytes
    int64_t abandoned = 0;   ///< fragmented messages dropped unfinished (a newer one, or eviction)
  };

  /// max_message_bytes: the largest payload reassembled (larger ones are dropped as too_large).
  explicit LcmReassembler(size_t max_message_bytes, size_t max_senders = 256,
                          size_t max_total_bytes = size_t{64} << 20);

  /// One datagram from `sender` (any key that tells senders apart: their address and port).
  void Add(const uint8_t* datagram, size_t size, uint64_t sender, const Deliver& deliver);

  const Counters& counters() const { return counters_; }
  /// Fragmented messages in the making.
  size_t partial() const { return partial_.size(); }

 private:
  struct Partial {
    uint64_t sender = 0;
    uint32_t seqno = 0;
    std::string channel;  // from fragment 0 (empty until it arrives)
    bool have_channel = false;
    std::vector<uint8_t> payload;
    std::vector<bool> got;  // by fragment number
    uint32_t remaining = 0;
  };
  void AddFragment(const uint8_t* datagram, size_t size, uint64_t sender, const Deliver& deliver);

  size_t max_message_bytes_;
  size_t max_senders_;
  size_t max_total_bytes_;
  size_t total_bytes_ = 0;  // of the partial messages' payloads
  std::list<Partial> partial_;  // most recently heard from first
  Counters counters_;
};

}  // namespace evb::protocol
