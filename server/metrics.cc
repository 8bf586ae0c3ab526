#include "server/metrics.h"

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>
#include <prometheus/metric_family.h>
#include <prometheus/text_serializer.h>

#include <cmath>

#include "core/base/check.h"

namespace evb::server {

namespace {

using prometheus::ClientMetric;
using prometheus::MetricFamily;
using prometheus::MetricType;

MetricFamily Family(const std::string& name, const std::string& help, MetricType type) {
  MetricFamily f;
  f.name = "evb_" + name;
  f.help = help;
  f.type = type;
  return f;
}

std::vector<MetricFamily> Families(const MetricsSnapshot& s) {
  std::vector<MetricFamily> out;
  for (const auto& c : s.counters) {
    MetricFamily f = Family(c.name + "_total", c.help, MetricType::Counter);
    ClientMetric m;
    m.counter.value = c.value;
    f.metric.push_back(m);
    out.push_back(std::move(f));
  }
  for (const auto& g : s.gauges) {
    MetricFamily f = Family(g.name, g.help, MetricType::Gauge);
    ClientMetric m;
    m.gauge.value = g.value;
    f.metric.push_back(m);
    out.push_back(std::move(f));
  }
  // per client (or group)
  struct PerTenant {
    const char* name;
    const char* help;
    double MetricsSnapshot::Tenant::*value;
    MetricType type;
  };
  const PerTenant per_tenant[] = {
      {"client_requests_total", "requests admitted, by client (or group)", &MetricsSnapshot::Tenant::requests,
       MetricType::Counter},
      {"client_rows_total", "rows handed to batches, by client", &MetricsSnapshot::Tenant::rows, MetricType::Counter},
      {"client_rejected_total", "requests refused at admission or preempted, by client",
       &MetricsSnapshot::Tenant::rejected, MetricType::Counter},
      {"client_deadline_expired_total", "requests answered DEADLINE_EXCEEDED, by client",
       &MetricsSnapshot::Tenant::expired, MetricType::Counter},
      {"client_in_flight", "requests admitted and not yet answered, by client", &MetricsSnapshot::Tenant::in_flight,
       MetricType::Gauge},
  };
  for (const PerTenant& p : per_tenant) {
    MetricFamily f = Family(p.name, p.help, p.type);
    for (const auto& t : s.tenants) {
      ClientMetric m;
      m.label.push_back({"client", t.name});
      (p.type == MetricType::Counter ? m.counter.value : m.gauge.value) = t.*p.value;
      f.metric.push_back(m);
    }
    out.push_back(std::move(f));
  }
  // latency
  MetricFamily f = Family("request_latency_seconds",
                          "receipt (the request's arrival in the server's socket, with the direct receiver) "
                          "to reply publication, per request answered",
                          MetricType::Histogram);
  ClientMetric m;
  const auto& cum = s.latency.cumulative;
  for (size_t i = 0; i < LatencyHistogram::kBoundsUs.size() && i < cum.size(); ++i)
    m.histogram.bucket.push_back({cum[i], LatencyHistogram::kBoundsUs[i] / 1e6});
  m.histogram.bucket.push_back({cum.empty() ? 0 : cum.back(), INFINITY});
  m.histogram.sample_count = cum.empty() ? 0 : cum.back();
  m.histogram.sample_sum = s.latency.sum_us * 1e-6;
  f.metric.push_back(m);
  out.push_back(std::move(f));
  return out;
}

}  // namespace

void LatencyHistogram::Record(double us) {
  size_t i = 0;
  while (i < kBoundsUs.size() && us > kBoundsUs[i]) ++i;
  counts_[i].fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(static_cast<uint64_t>(std::max(0.0, us) * 1000.0), std::memory_order_relaxed);
}

LatencyHistogram::Snapshot LatencyHistogram::Read() const {
  Snapshot s;
  uint64_t total = 0;
  for (size_t i = 0; i < counts_.size(); ++i) {
    total += counts_[i].load(std::memory_order_relaxed);
    s.cumulative.push_back(total);
  }
  s.sum_us = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) / 1000.0;
  return s;
}

class MetricsEndpoint::Collector : public prometheus::Collectable {
 public:
  explicit Collector(std::function<MetricsSnapshot()> snapshot) : snapshot_(std::move(snapshot)) {}
  std::vector<MetricFamily> Collect() const override { return Families(snapshot_()); }

 private:
  std::function<MetricsSnapshot()> snapshot_;
};

MetricsEndpoint::MetricsEndpoint(const std::string& address, int port, std::function<MetricsSnapshot()> snapshot)
    : collector_(std::make_shared<Collector>(std::move(snapshot))) {
  EVB_THROW_UNLESS(port >= 0 && port <= 65535, "--metrics-port must be in [0, 65535], got " << port);
  const std::string bind = address + ":" + std::to_string(port);
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(bind, 1);
  } catch (const std::exception& e) {
    EVB_THROW_UNLESS(false, "cannot serve metrics on " << bind << " (" << e.what()
                                                       << "): is the port taken? choose another --metrics-port");
  }
  exposer_->RegisterCollectable(collector_);
  const std::vector<int> ports = exposer_->GetListeningPorts();
  port_ = ports.empty() ? port : ports.front();
}

MetricsEndpoint::~MetricsEndpoint() = default;

std::string MetricsText(const MetricsSnapshot& snapshot) {
  return prometheus::TextSerializer().Serialize(Families(snapshot));
}

}  // namespace evb::server
