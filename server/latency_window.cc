#include "server/latency_window.h"

#include <algorithm>
#include <cmath>

#include "core/base/check.h"

namespace evb::server {

LatencyWindow::LatencyWindow(int capacity) {
  EVB_THROW_UNLESS(capacity > 0, "latency window capacity must be positive, got " << capacity);
  ring_.resize(static_cast<size_t>(capacity));
}

void LatencyWindow::Record(double value) {
  std::lock_guard<std::mutex> lock(mutex_);
  ring_[next_] = value;
  next_ = (next_ + 1) % ring_.size();
  if (next_ == 0) full_ = true;
}

LatencySummary LatencyWindow::Summary() const {
  std::vector<double> v;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    v.assign(ring_.begin(), full_ ? ring_.end() : ring_.begin() + static_cast<std::ptrdiff_t>(next_));
  }
  LatencySummary s;
  s.count = static_cast<int32_t>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  // nearest rank: the smallest value with at least q of the window at or below it
  const auto rank = [&](double q) {
    const auto k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::max<size_t>(k, 1) - 1];
  };
  s.p50 = rank(0.50);
  s.p90 = rank(0.90);
  s.p99 = rank(0.99);
  s.max = v.back();
  return s;
}

}  // namespace evb::server
