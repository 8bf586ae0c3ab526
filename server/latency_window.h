#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

namespace evb::server {

/// Percentiles of the last `capacity` latencies recorded (a ring; older ones fall out).
struct LatencySummary {
  int32_t count = 0;
  double p50 = 0, p90 = 0, p99 = 0, max = 0;
};

/// Threading: Record and Summary are safe for concurrent callers.
class LatencyWindow {
 public:
  explicit LatencyWindow(int capacity = 4096);
  void Record(double value);
  /// Nearest-rank percentiles of the window (all zero when empty).
  LatencySummary Summary() const;

 private:
  mutable std::mutex mutex_;
  std::vector<double> ring_;
  size_t next_ = 0;
  bool full_ = false;
};

}  // namespace evb::server
