// LatencyWindow's percentiles (nearest rank, selected rather than sorted) against the sorted
// window, on seeded random windows of many sizes, with ties and after the ring wraps.
#include "server/latency_window.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace evb::server {
namespace {

// the k-th smallest for k = ceil(q n) (at least 1) of the sorted values
double Rank(const std::vector<double>& sorted, double q) {
  const auto k = static_cast<size_t>(std::ceil(q * static_cast<double>(sorted.size())));
  return sorted[std::max<size_t>(k, 1) - 1];
}

TEST(LatencyWindowTest, PercentilesAreThoseOfTheSortedWindow) {
  std::mt19937_64 rng(20261224);
  for (const int capacity : {1, 2, 3, 7, 99, 100, 101, 1024}) {
    for (const bool ties : {false, true}) {
      for (const int recorded : {capacity / 2, capacity, capacity + 1, 3 * capacity + 5}) {
        if (recorded == 0) continue;
        LatencyWindow w(capacity);
        std::vector<double> all;
        std::uniform_real_distribution<double> u(0.0, 1000.0);
        std::uniform_int_distribution<int> few(0, 4);
        for (int i = 0; i < recorded; ++i) {
          const double v = ties ? 10.0 * few(rng) : u(rng);
          all.push_back(v);
          w.Record(v);
        }
        // the window holds the last `capacity` values
        std::vector<double> held(all.end() - std::min<ptrdiff_t>(capacity, recorded), all.end());
        std::sort(held.begin(), held.end());
        const LatencySummary s = w.Summary();
        SCOPED_TRACE(::testing::Message()
                     << "capacity " << capacity << ", recorded " << recorded << (ties ? ", ties" : ""));
        EXPECT_EQ(s.count, static_cast<int32_t>(held.size()));
        EXPECT_EQ(s.p50, Rank(held, 0.50));
        EXPECT_EQ(s.p90, Rank(held, 0.90));
        EXPECT_EQ(s.p99, Rank(held, 0.99));
        EXPECT_EQ(s.max, held.back());
      }
    }
  }
}

TEST(LatencyWindowTest, AnEmptyWindowSummarisesToZeros) {
  const LatencySummary s = LatencyWindow(16).Summary();
  EXPECT_EQ(s.count, 0);
  EXPECT_EQ(s.p50, 0.0);
  EXPECT_EQ(s.p99, 0.0);
  EXPECT_EQ(s.max, 0.0);
}

TEST(LatencyWindowTest, ARisingSequenceHasItsRanksWhereExpected) {
  LatencyWindow w(100);
  for (int i = 1; i <= 100; ++i) w.Record(static_cast<double>(101 - i));  // 100 down to 1
  const LatencySummary s = w.Summary();
  EXPECT_EQ(s.p50, 50.0);
  EXPECT_EQ(s.p90, 90.0);
  EXPECT_EQ(s.p99, 99.0);
  EXPECT_EQ(s.max, 100.0);
}

}  // namespace
}  // namespace evb::server
