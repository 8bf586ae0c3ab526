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
  // nearest rank: the smallest value with at least q of the window at or below it, the k-th
  // smallest for k = ceil(q n). Selected, not sorted (the status thread summarises a window per
  // listed client every period): each nth_element works on the part above the previous rank, so
  // the three ranks and the maximum cost a few passes over the window
  const auto index = [&](double q) {
    const auto k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return std::max<size_t>(k, 1) - 1;
  };
  size_t from = 0;
  double* at[3] = {&s.p50, &s.p90, &s.p99};
  const double qs[3] = {0.50, 0.90, 0.99};
  for (int i = 0; i < 3; ++i) {
    const size_t k = std::max(index(qs[i]), from);
    std::nth_element(v.begin() + static_cast<std::ptrdiff_t>(from),
                     v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    *at[i] = v[k];
    from = k;
  }
  s.max = *std::max_element(v.begin() + static_cast<std::ptrdiff_t>(from), v.end());
  return s;
}

}  // namespace evb::server
