// The Prometheus exposition: counters, gauges, per-client families and the latency histogram in
// the text format, and the endpoint answering a real HTTP scrape on localhost.
#include "server/metrics.h"

#include <gtest/gtest.h>

#include "tests/support/http_get.h"

namespace evb::server {
namespace {

MetricsSnapshot Example() {
  MetricsSnapshot s;
  s.counters.push_back({"requests", "messages received", 7});
  s.counters.push_back({"deadline_expired", "answered DEADLINE_EXCEEDED", 2});
  s.gauges.push_back({"in_flight", "admitted, not answered", 3});
  s.tenants.push_back({"learner-1", 4, 256, 1, 2, 1});
  s.tenants.push_back({"eval", 3, 64, 0, 0, 0});
  LatencyHistogram h;
  for (double us : {50.0, 300.0, 20000.0, 5e6}) h.Record(us);
  s.latency = h.Read();
  return s;
}

TEST(MetricsTest, TheHistogramCountsEachRecordInItsBucketCumulatively) {
  LatencyHistogram h;
  for (double us : {50.0, 100.0, 101.0, 20000.0, 5e6}) h.Record(us);
  const auto s = h.Read();
  ASSERT_EQ(s.cumulative.size(), LatencyHistogram::kBoundsUs.size() + 1);
  EXPECT_EQ(s.cumulative[0], 2u);  // <= 100 us: 50 and 100
  EXPECT_EQ(s.cumulative[1], 3u);  // <= 250 us
  EXPECT_EQ(s.cumulative[7], 4u);  // <= 25 ms
  EXPECT_EQ(s.cumulative[13], 4u);  // <= 2.5 s
  EXPECT_EQ(s.cumulative.back(), 5u);  // +Inf
  EXPECT_NEAR(s.sum_us, 50 + 100 + 101 + 20000 + 5e6, 1e-3);
}

TEST(MetricsTest, TheTextHoldsEveryFamilyWithItsLabels) {
  const std::string t = MetricsText(Example());
  for (const char* line : {"# TYPE evb_requests_total counter", "evb_requests_total 7",
                           "evb_deadline_expired_total 2", "# TYPE evb_in_flight gauge", "evb_in_flight 3",
                           "evb_client_rows_total{client=\"learner-1\"} 256", "evb_client_rows_total{client=\"eval\"} 64",
                           "evb_client_deadline_expired_total{client=\"learner-1\"} 2",
                           "evb_client_in_flight{client=\"learner-1\"} 1",
                           "# TYPE evb_request_latency_seconds histogram",
                           "evb_request_latency_seconds_bucket{le=\"0.0001\"} 1",
                           "evb_request_latency_seconds_bucket{le=\"0.025\"} 3",
                           "evb_request_latency_seconds_bucket{le=\"+Inf\"} 4", "evb_request_latency_seconds_count 4"})
    EXPECT_NE(t.find(line), std::string::npos) << "missing: " << line << "\n" << t;
}

using testing_support::HttpGet;

TEST(MetricsTest, TheEndpointAnswersAScrapeOnLocalhost) {
  int scrapes = 0;
  MetricsEndpoint dut("127.0.0.1", 0, [&] {
    ++scrapes;
    return Example();
  });
  ASSERT_GT(dut.port(), 0);
  const std::string response = HttpGet(dut.port(), "/metrics");
  EXPECT_NE(response.find("200"), std::string::npos) << response;
  EXPECT_NE(response.find("evb_client_rows_total{client=\"eval\"} 64"), std::string::npos) << response;
  EXPECT_EQ(scrapes, 1);
}

TEST(MetricsTest, ATakenPortIsAClearError) {
  MetricsEndpoint first("127.0.0.1", 0, [] { return MetricsSnapshot{}; });
  try {
    MetricsEndpoint second("127.0.0.1", first.port(), [] { return MetricsSnapshot{}; });
    FAIL() << "bound a taken port";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("--metrics-port"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace evb::server
