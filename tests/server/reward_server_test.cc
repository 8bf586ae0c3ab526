// The server's LCM loop in process over memq://: replies equal ScoreRequest, bad requests get
// their error reply, garbage and other types on the request channel do not stop it.
#include "server/reward_server.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/base/check.h"
#include "core/fit.h"
#include "core/io/npy.h"
#include "core/model_file.h"
#include "server/server_app.h"
#include "tests/support/expert_data.h"
#include "tests/support/requests.h"
#include "tests/support/scratch_dir.h"
#include "tests/support/thread_nice.h"

namespace evb::server {
namespace {

using Reply = evblcm::reward_reply;

class ReplyCollector {
 public:
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const Reply* msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    replies_[msg->request_id] = *msg;
    cv_.notify_all();
  }
  bool WaitFor(size_t n) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(20), [&] { return replies_.size() >= n; });
  }
  std::map<int64_t, Reply> replies() {
    std::lock_guard<std::mutex> lock(mutex_);
    return replies_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<int64_t, Reply> replies_;
};

class RewardServerTest : public ::testing::Test {
 protected:
  testing_support::ScratchDir scratch_{"reward_server_test_"};
  void SetUp() override {
    const testing_support::ExpertRows e = testing_support::LoadExpert("Walker2d", 1000);
    obs_ = e.obs;
    act_ = e.act;
    const std::string path = scratch_.File("walker.model");
    testing_support::SaveSmallEvbModel(e, path);
    models_.Load("walker", path);
    ASSERT_TRUE(lcm_.good());
    lcm_.subscribe("EVB_REWARD_REPLY_t1", &ReplyCollector::Handle, &collector_);
  }

  evblcm::reward_request Request(int64_t id, int first, int rows) const {
    return testing_support::MakeRequest(obs_, act_, id, "t1", "walker", first, rows);
  }

  // publishes n requests of 1000 rows at once to a server with this config; every one is answered
  std::map<int64_t, Reply> Flood(const ServerConfig& config, int n) {
    RewardServer dut(lcm_, lcm_, models_, config);
    dut.Start();
    for (int k = 0; k < n; ++k) {
      const auto r = Request(k, 0, 1000);
      lcm_.publish("EVB_REWARD_REQUEST", &r);
    }
    EXPECT_TRUE(collector_.WaitFor(static_cast<size_t>(n)));
    dut.Stop();
    rejected_counter_ = dut.counters().rejected_overloaded;
    return collector_.replies();
  }

  RowMatrix obs_, act_;
  int64_t rejected_counter_ = 0;
  ModelStore models_;
  lcm::LCM lcm_{"memq://"};
  ReplyCollector collector_;
};

TEST_F(RewardServerTest, RepliesEqualOfflineScoresAndBadInputIsAnswered) {
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  // garbage bytes and a message of another type first: the server must keep serving
  const char junk[] = "not an lcm message";
  lcm_.publish("EVB_REWARD_REQUEST", junk, sizeof junk);
  Reply wrong_type;
  wrong_type.rows = 0;
  lcm_.publish("EVB_REWARD_REQUEST", &wrong_type);
  for (int k = 0; k < 10; ++k) {
    const auto r = Request(k, 50 * k, 50);
    lcm_.publish("EVB_REWARD_REQUEST", &r);
  }
  auto bad = Request(100, 0, 3);
  bad.act[4] = NAN;
  lcm_.publish("EVB_REWARD_REQUEST", &bad);
  auto unknown = Request(101, 0, 3);
  unknown.model = "cheetah";
  lcm_.publish("EVB_REWARD_REQUEST", &unknown);
  ASSERT_TRUE(collector_.WaitFor(12));
  dut.Stop();

  const auto replies = collector_.replies();
  const auto model = models_.Find("walker");
  for (int k = 0; k < 10; ++k) {
    const Reply& reply = replies.at(k);
    ASSERT_EQ(reply.status, Reply::STATUS_OK) << reply.error;
    const Reply expected = ScoreRequest(Request(k, 50 * k, 50), *model);
    EXPECT_EQ(reply.omega, expected.omega);
    EXPECT_EQ(reply.reward, expected.reward);
  }
  EXPECT_EQ(replies.at(100).status, Reply::STATUS_BAD_REQUEST);
  EXPECT_NE(replies.at(100).error.find("row 0, column 4"), std::string::npos) << replies.at(100).error;
  EXPECT_EQ(replies.at(101).status, Reply::STATUS_UNKNOWN_MODEL);
  const ServerCounters c = dut.counters();
  EXPECT_EQ(c.requests, 14);
  EXPECT_EQ(c.rows, 500);
  EXPECT_EQ(c.errors(), 4);  // junk, wrong type, NaN, unknown model
  EXPECT_EQ(c.decode_errors, 2);
  EXPECT_EQ(c.bad_request, 1);
  EXPECT_EQ(c.unknown_model, 1);
}

TEST_F(RewardServerTest, OverloadIsAnsweredNotDropped) {
  ServerConfig config;
  config.max_in_flight = 1;
  const int n = 40;
  int ok = 0, rejected = 0;
  for (const auto& [id, reply] : Flood(config, n)) {
    if (reply.status == Reply::STATUS_OK) ++ok;
    if (reply.status == Reply::STATUS_REJECTED_OVERLOADED) ++rejected;
  }
  EXPECT_EQ(ok + rejected, n);  // every request answered, one way or the other
  EXPECT_GE(ok, 1);
  EXPECT_EQ(rejected_counter_, rejected);
}

class StatusCollector {
 public:
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const evblcm::server_status* msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    statuses_.push_back(*msg);
  }
  std::vector<evblcm::server_status> statuses() {
    std::lock_guard<std::mutex> lock(mutex_);
    return statuses_;
  }

 private:
  std::mutex mutex_;
  std::vector<evblcm::server_status> statuses_;
};

TEST_F(RewardServerTest, StatusReportsModelsCountersAndLatency) {
  StatusCollector status;
  lcm_.subscribe("EVB_REWARD_STATUS", &StatusCollector::Handle, &status);
  ServerConfig config;
  config.status_period_ms = 20;
  config.server_id = "test-server";
  // batches bounded by rows only, so each 100-row request is at most one batch however slowly
  // this build scores (a sanitizer's, under the time bound, would slice them)
  config.batching.max_batch_ms = 0;
  RewardServer dut(lcm_, lcm_, models_, config);
  dut.Start();
  for (int k = 0; k < 5; ++k) {
    const auto r = Request(k, 100 * k, 100);
    lcm_.publish("EVB_REWARD_REQUEST", &r);
  }
  auto bad = Request(9, 0, 2);
  bad.obs_len = 3;
  lcm_.publish("EVB_REWARD_REQUEST", &bad);
  ASSERT_TRUE(collector_.WaitFor(6));
  std::this_thread::sleep_for(std::chrono::milliseconds(60));  // at least one periodic status after the replies
  dut.Stop();
  // memq delivers on handle: the last status (published by Stop) is pumped here
  while (lcm_.handleTimeout(50) > 0) {
  }

  const auto all = status.statuses();
  ASSERT_GE(all.size(), 3u);  // at start, periodic, at stop
  EXPECT_EQ(all.front().stopping, 0);
  const evblcm::server_status& last = all.back();
  EXPECT_EQ(last.stopping, 1);
  EXPECT_EQ(last.server_id, "test-server");
  ASSERT_EQ(last.num_models, 1);
  EXPECT_EQ(last.models[0].name, "walker");
  EXPECT_EQ(last.models[0].estimator, "evb");
  EXPECT_EQ(last.models[0].obs_dim, 17);
  EXPECT_EQ(last.models[0].act_dim, 6);
  EXPECT_EQ(last.models[0].loads, 1);
  EXPECT_EQ(last.models[0].tau, models_.Find("walker")->transform().tau);
  EXPECT_EQ(last.requests, 6);
  EXPECT_EQ(last.replies_ok, 5);
  EXPECT_EQ(last.rows, 500);
  EXPECT_EQ(last.bad_request, 1);
  EXPECT_EQ(last.in_flight, 0);
  EXPECT_EQ(last.queue_depth, 0);
  EXPECT_EQ(last.latency_window, 5);
  EXPECT_GT(last.latency_p50_us, 0.0);
  EXPECT_LE(last.latency_p50_us, last.latency_p99_us);
  EXPECT_LE(last.latency_p99_us, last.latency_max_us);
  EXPECT_GE(last.batches, 1);
  EXPECT_LE(last.batches, 5);
  EXPECT_DOUBLE_EQ(last.mean_batch_rows, 500.0 / static_cast<double>(last.batches));
}

// the periodic status (a latency summary per listed client) runs RewardServer::kStatusNice
// levels below the threads that answer requests, so its work once a period waits for theirs
TEST_F(RewardServerTest, TheStatusThreadRunsBelowTheRequestThreads) {
  errno = 0;
  const int base = getpriority(PRIO_PROCESS, 0);  // this (the main) thread's
  ASSERT_FALSE(base == -1 && errno != 0);
  if (base > 19 - RewardServer::kStatusNice)
    GTEST_SKIP() << "the test runs at nice " << base << ": no room to lower a thread by "
                 << RewardServer::kStatusNice;
  ServerConfig config;
  config.status_period_ms = 20;
  RewardServer dut(lcm_, lcm_, models_, config);
  dut.Start();
  std::vector<int> status, dispatch;
  for (int tries = 0; tries < 500; ++tries) {  // the threads name (and lower) themselves once started
    status = testing_support::NiceOfThreads("evb-status");
    dispatch = testing_support::NiceOfThreads("evb-dispatch");
    if (status == std::vector<int>{base + RewardServer::kStatusNice} && !dispatch.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  dut.Stop();
  EXPECT_EQ(status, std::vector<int>{base + RewardServer::kStatusNice});
  EXPECT_EQ(dispatch, std::vector<int>{base}) << "the dispatch thread keeps the server's priority";
}

TEST_F(RewardServerTest, ARetryOfARequestStillInFlightIsAnsweredOnce) {
  ServerConfig config;
  config.batching.max_queue_delay_us = 300'000;  // the first copy waits in the queue
  RewardServer dut(lcm_, lcm_, models_, config);
  dut.Start();
  const auto r = Request(7, 0, 10);
  lcm_.publish("EVB_REWARD_REQUEST", &r);
  lcm_.publish("EVB_REWARD_REQUEST", &r);
  ASSERT_TRUE(collector_.WaitFor(1));
  // once answered, the same id is scored again (its reply may have been lost)
  for (int spin = 0; spin < 200 && dut.counters().replies_ok < 1; ++spin)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  lcm_.publish("EVB_REWARD_REQUEST", &r);
  for (int spin = 0; spin < 400 && dut.counters().replies_ok < 2; ++spin)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  dut.Stop();
  EXPECT_EQ(dut.counters().duplicate_requests, 1);
  EXPECT_EQ(dut.counters().replies_ok, 2);
}

TEST_F(RewardServerTest, QueuedRowsAreBoundedToo) {
  ServerConfig config;
  config.max_in_flight = 1000;
  config.max_queued_rows = 1000;  // one request of 1000 rows at a time
  config.batching.workers = 1;
  const int n = 30;
  int ok = 0, rejected = 0;
  for (const auto& [id, reply] : Flood(config, n)) {
    if (reply.status == Reply::STATUS_OK) ++ok;
    if (reply.status == Reply::STATUS_REJECTED_OVERLOADED) {
      ++rejected;
      EXPECT_NE(reply.error.find("over its fair share"), std::string::npos) << reply.error;
    }
  }
  EXPECT_EQ(ok + rejected, n);
  EXPECT_GE(ok, 1);
}

// the round trip over the server equals RewardModel::Score on all rows (what reward_score
// runs), bit for bit, for every estimator, with requests of uneven sizes coalesced into batches
struct EstimatorCase {
  const char* kind;
  const char* option;
  const char* value;
};

class RoundTripTest : public ::testing::TestWithParam<EstimatorCase> {};

TEST_P(RoundTripTest, ServerRepliesEqualOfflineScoring) {
  const auto e = testing_support::LoadExpert("Hopper", 1000);
  FitConfig fit;
  fit.estimator = GetParam().kind;
  fit.traj_len = 500;
  if (*GetParam().option) fit.options.Set(GetParam().option, GetParam().value);
  const testing_support::ScratchDir scratch("round_trip_");
  const std::string path = scratch.File(fit.estimator + ".model");
  SaveModel(path, FitRewardModel(e.obs, e.act, fit));
  ModelStore models;
  models.Load("m", path);
  const auto model = models.Find("m");
  Vector omega, reward;
  model->Score(ConcatRows(e.obs, e.act), &omega, &reward);

  lcm::LCM lcm("memq://");
  ReplyCollector collector;
  lcm.subscribe("EVB_REWARD_REPLY_rt", &ReplyCollector::Handle, &collector);
  ServerConfig config;
  config.batching.max_queue_delay_us = 3000;
  config.batching.max_batch_ms = 0;  // the row cap alone: coalescing, not slicing, is under test
  RewardServer dut(lcm, lcm, models, config);
  dut.Start();
  std::vector<std::pair<int, int>> spans;  // (first, rows), uneven
  for (int first = 0, k = 0; first < 1000; ++k) {
    const int rows = std::min(1000 - first, 1 + (k * 37) % 150);
    spans.emplace_back(first, rows);
    first += rows;
  }
  for (size_t k = 0; k < spans.size(); ++k) {
    const auto r = testing_support::MakeRequest(e.obs, e.act, static_cast<int64_t>(k), "rt", "m", spans[k].first,
                                                spans[k].second);
    lcm.publish("EVB_REWARD_REQUEST", &r);
  }
  ASSERT_TRUE(collector.WaitFor(spans.size()));
  dut.Stop();
  const auto replies = collector.replies();
  for (size_t k = 0; k < spans.size(); ++k) {
    const Reply& reply = replies.at(static_cast<int64_t>(k));
    ASSERT_EQ(reply.status, Reply::STATUS_OK) << reply.error;
    ASSERT_EQ(reply.rows, spans[k].second);
    for (int i = 0; i < reply.rows; ++i) {
      ASSERT_EQ(reply.omega[i], omega[spans[k].first + i]) << "request " << k << " row " << i;
      ASSERT_EQ(reply.reward[i], reward[spans[k].first + i]) << "request " << k << " row " << i;
    }
  }
  EXPECT_LT(dut.counters().batches, static_cast<int64_t>(spans.size()));  // requests were coalesced
}

INSTANTIATE_TEST_SUITE_P(AllEstimators, RoundTripTest,
                         ::testing::Values(EstimatorCase{"evb", "features", "64"}, EstimatorCase{"ij", "trees", "20"},
                                           EstimatorCase{"ntk", "inducing", "200"}, EstimatorCase{"kde", "", ""},
                                           EstimatorCase{"red", "epochs", "2"}),
                         [](const ::testing::TestParamInfo<EstimatorCase>& p) { return std::string(p.param.kind); });

}  // namespace
}  // namespace evb::server

namespace evb::server {
namespace {

int RunServer(std::vector<std::string> args, std::string* err_text) {
  args.insert(args.begin(), "reward_server");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  const int code = RunRewardServer(static_cast<int>(argv.size()), argv.data(), out, err);
  *err_text = err.str();
  return code;
}

TEST(RewardServerAppTest, FailsFastOnBadStartupInput) {
  std::string err;
  EXPECT_EQ(RunServer({}, &err), 2);
  EXPECT_NE(err.find("no model given"), std::string::npos) << err;
  EXPECT_EQ(RunServer({"--model", "justapath"}, &err), 2);
  EXPECT_NE(err.find("NAME=PATH"), std::string::npos) << err;
  EXPECT_EQ(RunServer({"--model", "m=/nonexistent/x.model"}, &err), 2);
  EXPECT_NE(err.find("/nonexistent/x.model: cannot open"), std::string::npos) << err;
  EXPECT_EQ(RunServer({"--model", "m=/nonexistent/x.model", "--bogus", "1"}, &err), 2);
  EXPECT_NE(err.find("--bogus"), std::string::npos) << err;
}

}  // namespace
}  // namespace evb::server
