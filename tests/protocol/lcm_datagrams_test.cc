// protocol::LcmReassembler on datagrams built by hand (LCM 1.3.1's format: lcm/udpm_util.h), and
// protocol::UdpmReceiver against what lcm::LCM itself publishes over real UDP (host-only
// multicast, group 239.255.93.8, ports 43930-43939: nothing else in the suite uses them).
#include "protocol/lcm_datagrams.h"

#include <gtest/gtest.h>
#include <poll.h>

#include <chrono>
#include <lcm/lcm-cpp.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/base/check.h"
#include "protocol/udpm_receiver.h"

namespace evb::protocol {
namespace {

void Put32(std::vector<uint8_t>* b, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b->push_back(static_cast<uint8_t>(v >> s));
}
void Put16(std::vector<uint8_t>* b, uint16_t v) {
  b->push_back(static_cast<uint8_t>(v >> 8));
  b->push_back(static_cast<uint8_t>(v));
}

std::vector<uint8_t> Short(uint32_t seqno, const std::string& channel, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> d;
  Put32(&d, 0x4c433032);
  Put32(&d, seqno);
  d.insert(d.end(), channel.begin(), channel.end());
  d.push_back(0);
  d.insert(d.end(), payload.begin(), payload.end());
  return d;
}

// the fragments of payload in pieces of `piece` bytes, fragment 0 carrying the channel
std::vector<std::vector<uint8_t>> Fragments(uint32_t seqno, const std::string& channel,
                                            const std::vector<uint8_t>& payload, size_t piece) {
  const size_t count = (payload.size() + piece - 1) / piece;
  std::vector<std::vector<uint8_t>> out;
  for (size_t k = 0; k < count; ++k) {
    std::vector<uint8_t> d;
    Put32(&d, 0x4c433033);
    Put32(&d, seqno);
    Put32(&d, static_cast<uint32_t>(payload.size()));
    Put32(&d, static_cast<uint32_t>(k * piece));
    Put16(&d, static_cast<uint16_t>(k));
    Put16(&d, static_cast<uint16_t>(count));
    if (k == 0) {
      d.insert(d.end(), channel.begin(), channel.end());
      d.push_back(0);
    }
    const size_t end = std::min(payload.size(), (k + 1) * piece);
    d.insert(d.end(), payload.begin() + static_cast<long>(k * piece), payload.begin() + static_cast<long>(end));
    out.push_back(std::move(d));
  }
  return out;
}

std::vector<uint8_t> Bytes(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<uint8_t> b(n);
  for (auto& x : b) x = static_cast<uint8_t>(rng());
  return b;
}

struct Got {
  std::string channel;
  std::vector<uint8_t> payload;
};

struct Collector {
  std::vector<Got> got;
  LcmReassembler::Deliver deliver() {
    return [this](std::string_view c, const uint8_t* d, size_t n) { got.push_back({std::string(c), {d, d + n}}); };
  }
};

TEST(LcmReassemblerTest, AShortMessageIsDeliveredWhole) {
  LcmReassembler r(1 << 20);
  Collector c;
  const auto payload = Bytes(300, 1);
  const auto d = Short(7, "EVB_REWARD_REPLY_a", payload);
  r.Add(d.data(), d.size(), 1, c.deliver());
  ASSERT_EQ(c.got.size(), 1u);
  EXPECT_EQ(c.got[0].channel, "EVB_REWARD_REPLY_a");
  EXPECT_EQ(c.got[0].payload, payload);
  EXPECT_EQ(r.counters().messages, 1);
  // an empty payload is a message too
  const auto e = Short(8, "X", {});
  r.Add(e.data(), e.size(), 1, c.deliver());
  ASSERT_EQ(c.got.size(), 2u);
  EXPECT_TRUE(c.got[1].payload.empty());
}

TEST(LcmReassemblerTest, FragmentsInAnyOrderWithDuplicatesMakeOneMessage) {
  const auto payload = Bytes(10000, 2);
  auto frags = Fragments(3, "CH", payload, 1500);
  ASSERT_EQ(frags.size(), 7u);
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    std::shuffle(frags.begin(), frags.end(), rng);
    LcmReassembler r(1 << 20);
    Collector c;
    for (size_t k = 0; k < frags.size(); ++k) {
      r.Add(frags[k].data(), frags[k].size(), 9, c.deliver());
      if (k == 2) r.Add(frags[1].data(), frags[1].size(), 9, c.deliver());  // a duplicate
      if (k + 1 < frags.size()) {
        EXPECT_TRUE(c.got.empty()) << "delivered before its last fragment";
      }
    }
    ASSERT_EQ(c.got.size(), 1u) << "trial " << trial;
    EXPECT_EQ(c.got[0].channel, "CH");
    EXPECT_EQ(c.got[0].payload, payload);
    EXPECT_EQ(r.partial(), 0u);
  }
}

TEST(LcmReassemblerTest, SendersAreAssembledApartAndANewSequenceNumberDropsTheOld) {
  const auto a = Bytes(5000, 3), b = Bytes(4000, 4);
  const auto fa = Fragments(1, "A", a, 1000), fb = Fragments(1, "B", b, 1000);
  LcmReassembler r(1 << 20);
  Collector c;
  // interleaved from two senders
  for (size_t k = 0; k < 5; ++k) {
    r.Add(fa[k].data(), fa[k].size(), 100, c.deliver());
    if (k < fb.size()) r.Add(fb[k].data(), fb[k].size(), 200, c.deliver());
  }
  ASSERT_EQ(c.got.size(), 2u);
  EXPECT_EQ(c.got[0].payload, b);  // B had fewer fragments: done first
  EXPECT_EQ(c.got[1].payload, a);
  // half of message 2, then message 3 from the same sender: 2 is abandoned, 3 delivered
  const auto f2 = Fragments(2, "A", a, 1000), f3 = Fragments(3, "A", b, 1000);
  r.Add(f2[0].data(), f2[0].size(), 100, c.deliver());
  r.Add(f2[1].data(), f2[1].size(), 100, c.deliver());
  for (const auto& f : f3) r.Add(f.data(), f.size(), 100, c.deliver());
  ASSERT_EQ(c.got.size(), 3u);
  EXPECT_EQ(c.got[2].payload, b);
  EXPECT_EQ(r.counters().abandoned, 1);
  // the rest of message 2 now starts a new partial message that never completes
  r.Add(f2[2].data(), f2[2].size(), 100, c.deliver());
  EXPECT_EQ(c.got.size(), 3u);
}

TEST(LcmReassemblerTest, MalformedAndOversizedDatagramsAreCountedNeverDelivered) {
  LcmReassembler r(1000);
  Collector c;
  const auto deliver = c.deliver();
  const std::vector<uint8_t> tiny = {0x4c, 0x43, 0x30};
  r.Add(tiny.data(), tiny.size(), 1, deliver);
  auto bad_magic = Short(1, "C", Bytes(10, 1));
  bad_magic[3] = 'X';
  r.Add(bad_magic.data(), bad_magic.size(), 1, deliver);
  auto no_nul = Short(1, "C", {});
  no_nul.pop_back();  // the channel's NUL
  r.Add(no_nul.data(), no_nul.size(), 1, deliver);
  const auto long_channel = Short(1, std::string(64, 'c'), Bytes(10, 1));
  r.Add(long_channel.data(), long_channel.size(), 1, deliver);
  const auto empty_channel = Short(1, "", Bytes(10, 1));
  r.Add(empty_channel.data(), empty_channel.size(), 1, deliver);
  EXPECT_EQ(r.counters().malformed, 5);
  const auto big = Short(1, "C", Bytes(1001, 1));
  r.Add(big.data(), big.size(), 1, deliver);
  auto frag = Fragments(1, "C", Bytes(2000, 1), 600);
  r.Add(frag[0].data(), frag[0].size(), 1, deliver);
  EXPECT_EQ(r.counters().too_large, 2);
  // a fragment whose piece runs past the message's size, and one numbered past its count
  LcmReassembler ok(1 << 20);
  auto f = Fragments(1, "C", Bytes(2000, 1), 600);
  f[2][13] = 0x07;  // its offset 1200 (0x0004b0) -> 0x0704b0: past the end
  ok.Add(f[2].data(), f[2].size(), 1, deliver);
  f[3][17] = 9;  // fragment 9 of 4
  ok.Add(f[3].data(), f[3].size(), 1, deliver);
  EXPECT_EQ(ok.counters().malformed, 2);
  EXPECT_TRUE(c.got.empty());
}

TEST(LcmReassemblerTest, SendersBeyondTheTableEvictTheLeastRecent) {
  LcmReassembler r(1 << 20, /*max_senders=*/2);
  Collector c;
  const auto p = Bytes(3000, 6);
  const auto f = Fragments(1, "C", p, 1000);
  for (uint64_t sender : {1, 2, 3}) r.Add(f[0].data(), f[0].size(), sender, c.deliver());
  EXPECT_EQ(r.partial(), 2u);
  EXPECT_EQ(r.counters().abandoned, 1);
  // sender 1 was evicted: its remaining fragments start over and do not complete
  r.Add(f[1].data(), f[1].size(), 1, c.deliver());
  r.Add(f[2].data(), f[2].size(), 1, c.deliver());
  EXPECT_TRUE(c.got.empty());
  // sender 3 completes
  r.Add(f[1].data(), f[1].size(), 3, c.deliver());
  r.Add(f[2].data(), f[2].size(), 3, c.deliver());
  ASSERT_EQ(c.got.size(), 1u);
  EXPECT_EQ(c.got[0].payload, p);
}

TEST(LcmReassemblerTest, PartialMessagesStayWithinTheTotalBound) {
  // 3 partial messages of 4000 bytes fit in 10000: the fourth sender evicts the oldest
  LcmReassembler r(1 << 20, /*max_senders=*/100, /*max_total_bytes=*/10000);
  Collector c;
  const auto f = Fragments(1, "C", Bytes(4000, 7), 1000);
  for (uint64_t sender = 1; sender <= 4; ++sender) r.Add(f[0].data(), f[0].size(), sender, c.deliver());
  EXPECT_EQ(r.partial(), 2u);
  EXPECT_EQ(r.counters().abandoned, 2);
  // a message larger than the whole bound is refused as too large
  LcmReassembler small(1 << 20, 100, 3000);
  small.Add(f[0].data(), f[0].size(), 1, c.deliver());
  EXPECT_EQ(small.counters().too_large, 1);
  EXPECT_EQ(small.partial(), 0u);
}

// what lcm::LCM publishes (short and fragmented) arrives through UdpmReceiver byte for byte
TEST(UdpmReceiverTest, ReceivesWhatLcmPublishesShortAndFragmented) {
  const std::string url = "udpm://239.255.93.8:43931?ttl=0&recv_buf_size=4194304";
  UdpmReceiver receiver(url, 8 << 20);
  EXPECT_EQ(receiver.port(), 43931);
  EXPECT_GT(receiver.receive_buffer_bytes(), 0);
  lcm::LCM sender(url);
  ASSERT_TRUE(sender.good());
  const std::vector<std::vector<uint8_t>> sent = {Bytes(10, 1), Bytes(65000, 2), Bytes(300000, 3), Bytes(0, 4)};
  std::vector<Got> got;
  for (size_t k = 0; k < sent.size(); ++k) {
    ASSERT_EQ(sender.publish("CH_" + std::to_string(k), sent[k].data(), static_cast<unsigned>(sent[k].size())), 0);
    // poll until this message is whole (others on the group, e.g. LCM's self test, are ignored)
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (got.size() <= k && std::chrono::steady_clock::now() < until) {
      pollfd p{receiver.fd(), POLLIN, 0};
      if (::poll(&p, 1, 100) > 0)
        receiver.Drain([&](std::string_view c, const uint8_t* d, size_t n) {
          if (c.rfind("CH_", 0) == 0) got.push_back({std::string(c), {d, d + n}});
        });
    }
    ASSERT_EQ(got.size(), k + 1) << "message " << k << " of " << sent[k].size() << " bytes did not arrive";
    EXPECT_EQ(got[k].channel, "CH_" + std::to_string(k));
    EXPECT_EQ(got[k].payload, sent[k]) << "message " << k;
  }
  EXPECT_EQ(receiver.counters().malformed, 0);
  EXPECT_EQ(receiver.Drain([](std::string_view, const uint8_t*, size_t) {}), 0);  // nothing left
}

int64_t UnixNanos() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// each message comes with the kernel's receipt time of its last datagram: after the publish, before
// the read that came 50 ms later (so the server can count the time a request waited in its socket)
TEST(UdpmReceiverTest, EachMessageComesWithItsReceiptTime) {
  const std::string url = "udpm://239.255.93.8:43933?ttl=0&recv_buf_size=4194304";
  UdpmReceiver receiver(url, 8 << 20);
  lcm::LCM sender(url);
  ASSERT_TRUE(sender.good());
  for (const size_t size : {size_t{100}, size_t{200000}}) {  // one datagram, then fragments
    const std::vector<uint8_t> payload = Bytes(size, 7);
    const int64_t before = UnixNanos();
    ASSERT_EQ(sender.publish("TS", payload.data(), static_cast<unsigned>(payload.size())), 0);
    const int64_t after = UnixNanos();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    int64_t arrival = -1, read_at = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (arrival < 0 && std::chrono::steady_clock::now() < until) {
      pollfd p{receiver.fd(), POLLIN, 0};
      if (::poll(&p, 1, 100) > 0)
        receiver.Drain([&](std::string_view c, const uint8_t*, size_t n) {
          if (c != "TS" || n != size) return;
          arrival = receiver.arrival_unix_ns();
          read_at = UnixNanos();
        });
    }
    ASSERT_GE(arrival, 0) << size << " bytes did not arrive";
    EXPECT_GE(arrival, before) << size;
    EXPECT_LE(arrival, after + 5000000) << size;  // the loopback delivers within the publish call
    EXPECT_GE(read_at - arrival, 50000000) << size;
  }
  EXPECT_EQ(receiver.arrival_unix_ns(), 0);  // outside a delivery: none
}

TEST(UdpmReceiverTest, BadUrlsFailNamingTheProblem) {
  const auto message = [](const std::string& url) {
    try {
      UdpmReceiver r(url, 1024);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("memq://").find("needs a udpm URL"), std::string::npos);
  EXPECT_NE(message("udpm://239.255.93.8").find("has no port"), std::string::npos);
  EXPECT_NE(message("udpm://239.255.93.8:0").find("bad port"), std::string::npos);
  EXPECT_NE(message("udpm://10.0.0.1:43932").find("not a multicast address"), std::string::npos);
}

}  // namespace
}  // namespace evb::protocol
