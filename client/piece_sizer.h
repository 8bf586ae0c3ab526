#pragma once

#include <cstdint>
#include <mutex>
#include <utility>
#include <vector>

namespace evb::client {

/// Rows [begin, end) of a request's pieces: n rows cut into the fewest pieces of at most
/// `max_rows` each, as equal as possible (sizes differ by at most one row), in order.
std::vector<std::pair<int64_t, int64_t>> SplitRows(int64_t n, int64_t max_rows);

/// The size, in rows, of the pieces a client cuts large requests into. It starts at the limit
/// (what the server's receive buffer holds, from its status, or the client's own default),
/// halves when a piece needed resends for loss (a message that keeps being lost is too large for
/// the path while the server is busy: every retry of the same size would be lost again), never
/// below min_rows, and doubles back towards the limit after grow_after pieces in a row went
/// through at the first send. Additive-increase would be gentler; doubling recovers a restarted
/// server's full size within a few dozen pieces.
///
/// Threading: every method is safe for concurrent callers.
class PieceSizer {
 public:
  explicit PieceSizer(int64_t limit_rows, int64_t min_rows = 64, int grow_after = 8);
  /// The piece size now.
  int64_t rows() const;
  int64_t limit() const;
  /// A new limit (the server's status said what it takes); the piece size is capped by it.
  void SetLimit(int64_t limit_rows);
  /// A piece finished: `lost_sends` is how many of its sends got no reply in time.
  void OnPieceDone(int lost_sends);
  /// Times the size was halved.
  int64_t shrinks() const;

 private:
  mutable std::mutex mutex_;
  int64_t limit_, min_, rows_;
  int grow_after_;
  int clean_ = 0;
  int64_t shrinks_ = 0;
};

}  // namespace evb::client
