// ConcurrencyMeter on made-up times: a call alone ran with 1, two calls over the same span with
// 2 each, a call half of whose time another shared with 1.5, and three staggered calls each with
// the count their spans imply.
#include "server/concurrency_meter.h"

#include <gtest/gtest.h>

namespace evb::server {
namespace {

using Clock = ConcurrencyMeter::Clock;
Clock::time_point At(int us) { return Clock::time_point{} + std::chrono::microseconds(1000000 + us); }

TEST(ConcurrencyMeterTest, ACallAloneRanWithOne) {
  ConcurrencyMeter m;
  const auto t = m.Begin(At(0));
  EXPECT_EQ(m.running(), 1);
  EXPECT_DOUBLE_EQ(m.End(t, At(500)), 1.0);
  EXPECT_EQ(m.running(), 0);
  // an idle gap counts for nothing
  const auto u = m.Begin(At(2000));
  EXPECT_DOUBLE_EQ(m.End(u, At(2100)), 1.0);
}

TEST(ConcurrencyMeterTest, OverlapsCountForTheTimeTheyShare) {
  ConcurrencyMeter m;
  // a and b over the same 1000 us
  const auto a = m.Begin(At(0));
  const auto b = m.Begin(At(0));
  EXPECT_DOUBLE_EQ(m.End(a, At(1000)), 2.0);
  EXPECT_DOUBLE_EQ(m.End(b, At(1000)), 2.0);
  // c over [2000, 3000), d over [2500, 3500): each shares half its time
  const auto c = m.Begin(At(2000));
  const auto d = m.Begin(At(2500));
  EXPECT_DOUBLE_EQ(m.End(c, At(3000)), 1.5);
  EXPECT_DOUBLE_EQ(m.End(d, At(3500)), 1.5);
  // e over [4000, 5000) with f [4200, 4400) and g [4400, 4800) inside it: 1 + 600/1000
  const auto e = m.Begin(At(4000));
  const auto f = m.Begin(At(4200));
  EXPECT_DOUBLE_EQ(m.End(f, At(4400)), 2.0);
  const auto g = m.Begin(At(4400));
  EXPECT_DOUBLE_EQ(m.End(g, At(4800)), 2.0);
  EXPECT_DOUBLE_EQ(m.End(e, At(5000)), 1.6);
  EXPECT_EQ(m.running(), 0);
}

TEST(ConcurrencyMeterTest, AZeroLengthCallCountsAsAlone) {
  ConcurrencyMeter m;
  const auto t = m.Begin(At(10));
  EXPECT_DOUBLE_EQ(m.End(t, At(10)), 1.0);
}

}  // namespace
}  // namespace evb::server
