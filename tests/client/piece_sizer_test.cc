// How a client cuts large requests into pieces and adapts their size to loss.
#include "client/piece_sizer.h"

#include <gtest/gtest.h>

namespace evb::client {
namespace {

TEST(SplitRowsTest, FewestNearlyEqualPiecesCoveringEveryRowInOrder) {
  EXPECT_TRUE(SplitRows(0, 10).empty());
  EXPECT_EQ(SplitRows(5, 10), (std::vector<std::pair<int64_t, int64_t>>{{0, 5}}));
  EXPECT_EQ(SplitRows(10, 10), (std::vector<std::pair<int64_t, int64_t>>{{0, 10}}));
  EXPECT_EQ(SplitRows(11, 10), (std::vector<std::pair<int64_t, int64_t>>{{0, 6}, {6, 11}}));
  for (int64_t n : {1, 7, 4096, 200000})
    for (int64_t cap : {1, 3, 64, 1000, 4096}) {
      const auto p = SplitRows(n, cap);
      ASSERT_EQ(static_cast<int64_t>(p.size()), (n + cap - 1) / cap) << n << " " << cap;
      int64_t at = 0, lo = INT64_MAX, hi = 0;
      for (const auto& [b, e] : p) {
        EXPECT_EQ(b, at);
        EXPECT_LE(e - b, cap);
        lo = std::min(lo, e - b);
        hi = std::max(hi, e - b);
        at = e;
      }
      EXPECT_EQ(at, n);
      EXPECT_LE(hi - lo, 1);
    }
}

TEST(PieceSizerTest, HalvesOnLossDownToTheFloorAndGrowsBackAfterCleanPieces) {
  PieceSizer s(4096, 64, 3);
  EXPECT_EQ(s.rows(), 4096);
  s.OnPieceDone(0);
  EXPECT_EQ(s.rows(), 4096);  // never above the limit
  s.OnPieceDone(2);
  EXPECT_EQ(s.rows(), 2048);
  for (int i = 0; i < 10; ++i) s.OnPieceDone(1);
  EXPECT_EQ(s.rows(), 64);  // the floor
  EXPECT_EQ(s.shrinks(), 6);  // 4096 -> 64 is six halvings
  s.OnPieceDone(0);
  s.OnPieceDone(0);
  EXPECT_EQ(s.rows(), 64);
  s.OnPieceDone(0);  // the third clean piece in a row
  EXPECT_EQ(s.rows(), 128);
  s.OnPieceDone(0);
  s.OnPieceDone(1);  // a loss resets the run of clean pieces
  EXPECT_EQ(s.rows(), 64);
}

TEST(PieceSizerTest, ANewLimitCapsThePieceSize) {
  PieceSizer s(4096);
  s.SetLimit(1000);
  EXPECT_EQ(s.rows(), 1000);
  EXPECT_EQ(s.limit(), 1000);
  for (int i = 0; i < 100; ++i) s.OnPieceDone(0);
  EXPECT_EQ(s.rows(), 1000);
  s.SetLimit(8192);  // a larger limit is reached by growing, not at once
  EXPECT_EQ(s.rows(), 1000);
  for (int i = 0; i < 8; ++i) s.OnPieceDone(0);
  EXPECT_EQ(s.rows(), 2000);
}

}  // namespace
}  // namespace evb::client
