#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace prometheus {
class Exposer;
}

namespace evb::server {

/// Request latency in fixed buckets, recorded without a lock (one relaxed add per bucket hit),
/// read by a metrics scrape.
class LatencyHistogram {
 public:
  /// Bucket upper bounds, microseconds (then +Inf).
  static constexpr std::array<double, 14> kBoundsUs = {100,   250,   500,    1000,   2500,   5000,   10000,
                                                       25000, 50000, 100000, 250000, 500000, 1000000, 2500000};
  struct Snapshot {
    std::vector<uint64_t> cumulative;  ///< per bound, then the total (the +Inf bucket)
    double sum_us = 0;
  };
  void Record(double us);
  Snapshot Read() const;

 private:
  std::array<std::atomic<uint64_t>, kBoundsUs.size() + 1> counts_{};
  std::atomic<uint64_t> sum_ns_{0};
};

/// What one scrape shows (built by the server at scrape time, off the request path).
struct MetricsSnapshot {
  struct Value {
    std::string name;  ///< without the evb_ prefix
    std::string help;
    double value = 0;
  };
  struct Tenant {
    std::string name;
    double requests = 0, rows = 0, rejected = 0, expired = 0, in_flight = 0;
  };
  std::vector<Value> counters;  ///< monotonic totals (exported as <name>_total)
  std::vector<Value> gauges;
  std::vector<Tenant> tenants;
  LatencyHistogram::Snapshot latency;
};

/// The Prometheus text endpoint: /metrics on address:port (prometheus-cpp's pull exposer, its
/// own threads), built from `snapshot` at each scrape. Families: evb_<counter>_total,
/// evb_<gauge>, evb_client_{requests,rows,rejected,deadline_expired}_total and
/// evb_client_in_flight labelled by client, evb_request_latency_seconds (a histogram).
/// Throws InputError when the address cannot be bound (naming it and --metrics-port).
class MetricsEndpoint {
 public:
  MetricsEndpoint(const std::string& address, int port, std::function<MetricsSnapshot()> snapshot);
  ~MetricsEndpoint();
  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;
  /// The port bound (the one asked for, or the one the kernel chose for 0).
  int port() const { return port_; }

 private:
  class Collector;
  std::shared_ptr<Collector> collector_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
};

/// The Prometheus text exposition of a snapshot (what /metrics serves), for tests and tools.
std::string MetricsText(const MetricsSnapshot& snapshot);

}  // namespace evb::server
