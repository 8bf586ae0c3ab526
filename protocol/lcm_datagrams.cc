#include "protocol/lcm_datagrams.h"

#include <algorithm>
#include <cstring>

namespace evb::protocol {

namespace {
constexpr uint32_t kMagicShort = 0x4c433032;  // "LC02"
constexpr uint32_t kMagicLong = 0x4c433033;   // "LC03"
constexpr size_t kShortHeader = 8;
constexpr size_t kLongHeader = 20;
constexpr size_t kMaxChannel = 63;  // LCM_MAX_CHANNEL_NAME_LENGTH

uint32_t Be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
uint16_t Be16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }

// the channel at [p, p + n): its length up to the NUL, or n + 1 when there is none within reach
size_t ChannelLength(const uint8_t* p, size_t n) {
  const size_t reach = std::min(n, kMaxChannel + 1);
  const void* nul = std::memchr(p, 0, reach);
  return nul ? static_cast<size_t>(static_cast<const uint8_t*>(nul) - p) : n + 1;
}
}  // namespace

LcmReassembler::LcmReassembler(size_t max_message_bytes, size_t max_senders, size_t max_total_bytes)
    : max_message_bytes_(std::min(max_message_bytes, max_total_bytes)),
      max_senders_(std::max<size_t>(max_senders, 1)),
      max_total_bytes_(max_total_bytes) {}

void LcmReassembler::Add(const uint8_t* datagram, size_t size, uint64_t sender, const Deliver& deliver) {
  if (size < kShortHeader) {
    ++counters_.malformed;
    return;
  }
  const uint32_t magic = Be32(datagram);
  if (magic == kMagicLong) {
    AddFragment(datagram, size, sender, deliver);
    return;
  }
  if (magic != kMagicShort) {
    ++counters_.malformed;
    return;
  }
  const uint8_t* body = datagram + kShortHeader;
  const size_t n = size - kShortHeader;
  const size_t channel = ChannelLength(body, n);
  if (channel == 0 || channel >= n + 1 || channel > kMaxChannel) {
    ++counters_.malformed;
    return;
  }
  const size_t payload = n - channel - 1;
  if (payload > max_message_bytes_) {
    ++counters_.too_large;
    return;
  }
  ++counters_.messages;
  deliver(std::string_view(reinterpret_cast<const char*>(body), channel), body + channel + 1, payload);
}

void LcmReassembler::AddFragment(const uint8_t* datagram, size_t size, uint64_t sender, const Deliver& deliver) {
  if (size < kLongHeader) {
    ++counters_.malformed;
    return;
  }
  const uint32_t seqno = Be32(datagram + 4);
  const uint32_t total = Be32(datagram + 8);
  const uint32_t offset = Be32(datagram + 12);
  const uint16_t number = Be16(datagram + 16);
  const uint16_t count = Be16(datagram + 18);
  const uint8_t* body = datagram + kLongHeader;
  size_t n = size - kLongHeader;
  if (count == 0 || number >= count) {
    ++counters_.malformed;
    return;
  }
  if (total > max_message_bytes_) {
    ++counters_.too_large;
    return;
  }
  std::string_view channel;
  if (number == 0) {
    const size_t c = ChannelLength(body, n);
    if (c == 0 || c >= n + 1 || c > kMaxChannel) {
      ++counters_.malformed;
      return;
    }
    channel = std::string_view(reinterpret_cast<const char*>(body), c);
    body += c + 1;
    n -= c + 1;
  }
  if (offset > total || n > total - offset) {
    ++counters_.malformed;
    return;
  }
  // the sender's message in the making: this one, or a new one in its place
  auto it = std::find_if(partial_.begin(), partial_.end(), [&](const Partial& p) { return p.sender == sender; });
  if (it != partial_.end() && (it->seqno != seqno || it->payload.size() != total || it->got.size() != count)) {
    ++counters_.abandoned;
    total_bytes_ -= it->payload.size();
    partial_.erase(it);
    it = partial_.end();
  }
  if (it == partial_.end()) {
    while (!partial_.empty() && (partial_.size() >= max_senders_ || total_bytes_ + total > max_total_bytes_)) {
      ++counters_.abandoned;
      total_bytes_ -= partial_.back().payload.size();
      partial_.pop_back();
    }
    total_bytes_ += total;
    Partial p;
    p.sender = sender;
    p.seqno = seqno;
    p.payload.resize(total);
    p.got.assign(count, false);
    p.remaining = count;
    partial_.push_front(std::move(p));
    it = partial_.begin();
  } else if (it != partial_.begin()) {
    partial_.splice(partial_.begin(), partial_, it);  // most recently heard from first
    it = partial_.begin();
  }
  Partial& p = *it;
  if (p.got[number]) return;  // a duplicate
  p.got[number] = true;
  --p.remaining;
  if (number == 0) {
    p.channel.assign(channel);
    p.have_channel = true;
  }
  if (n > 0) std::memcpy(p.payload.data() + offset, body, n);
  if (p.remaining > 0) return;
  ++counters_.messages;
  const Partial done = std::move(p);  // delivered after it leaves the store (deliver may take long)
  total_bytes_ -= done.payload.size();
  partial_.erase(it);
  deliver(done.channel, done.payload.data(), done.payload.size());
}

}  // namespace evb::protocol
