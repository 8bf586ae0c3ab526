#include "client/piece_sizer.h"

#include <algorithm>

#include "core/base/check.h"

namespace evb::client {

std::vector<std::pair<int64_t, int64_t>> SplitRows(int64_t n, int64_t max_rows) {
  EVB_DEMAND(n >= 0 && max_rows >= 1);
  std::vector<std::pair<int64_t, int64_t>> pieces;
  if (n == 0) return pieces;
  const int64_t k = (n + max_rows - 1) / max_rows;
  const int64_t base = n / k, extra = n % k;
  int64_t at = 0;
  for (int64_t i = 0; i < k; ++i) {
    const int64_t len = base + (i < extra ? 1 : 0);
    pieces.emplace_back(at, at + len);
    at += len;
  }
  return pieces;
}

PieceSizer::PieceSizer(int64_t limit_rows, int64_t min_rows, int grow_after)
    : limit_(std::max<int64_t>(1, limit_rows)),
      min_(std::clamp<int64_t>(min_rows, 1, std::max<int64_t>(1, limit_rows))),
      rows_(limit_),
      grow_after_(std::max(1, grow_after)) {}

int64_t PieceSizer::rows() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rows_;
}

int64_t PieceSizer::limit() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return limit_;
}

int64_t PieceSizer::shrinks() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return shrinks_;
}

void PieceSizer::SetLimit(int64_t limit_rows) {
  std::lock_guard<std::mutex> lock(mutex_);
  limit_ = std::max<int64_t>(1, limit_rows);
  min_ = std::min(min_, limit_);
  rows_ = std::min(rows_, limit_);
}

void PieceSizer::OnPieceDone(int lost_sends) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (lost_sends > 0) {
    const int64_t halved = std::max(min_, rows_ / 2);
    if (halved < rows_) ++shrinks_;
    rows_ = halved;
    clean_ = 0;
    return;
  }
  if (++clean_ >= grow_after_) {
    rows_ = std::min(limit_, rows_ * 2);
    clean_ = 0;
  }
}

}  // namespace evb::client
