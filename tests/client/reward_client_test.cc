// RewardClient against a scripted fake server over memq://: lost requests and replies are
// retried, duplicates and late replies discarded, overload ridden out, malformed replies never
// handed out, deadlines and in-flight bounds kept, several caller threads served correctly.
#include "client/reward_client.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"

namespace evb::client {
namespace {

using Reply = evblcm::reward_reply;
using Request = evblcm::reward_request;

// what the fake server does with one arrival of a request (attempt counts from 1)
enum class Act { kReply, kDrop, kReplyTwice, kOverloaded, kWrongRows, kBadRequest, kReplyAfter60ms };

// omega = row sum, reward = the row's first observation: a result proves which rows it scored
Reply Answer(const Request& r) {
  Reply reply;
  reply.request_id = r.request_id;
  reply.client_id = r.client_id;
  reply.request_send_utime = r.send_utime;
  reply.status = Reply::STATUS_OK;
  reply.server_utime = 0;
  reply.queue_us = 1;
  reply.compute_us = 2;
  reply.rows = r.rows;
  for (int i = 0; i < r.rows; ++i) {
    double sum = 0;
    for (int j = 0; j < r.obs_dim; ++j) sum += r.obs[static_cast<size_t>(i * r.obs_dim + j)];
    for (int j = 0; j < r.act_dim; ++j) sum += r.act[static_cast<size_t>(i * r.act_dim + j)];
    reply.omega.push_back(sum);
    reply.reward.push_back(r.obs[static_cast<size_t>(i * r.obs_dim)]);
  }
  return reply;
}

class FakeServer {
 public:
  using Script = std::function<Act(int64_t id, int attempt)>;
  FakeServer(lcm::LCM& lcm, Script script) : lcm_(lcm), script_(std::move(script)) {
    lcm_.subscribe("EVB_REWARD_REQUEST", &FakeServer::Handle, this);
  }
  // runs on the client's pump thread (memq delivers on handle)
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const Request* r) {
    int attempt;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      attempt = ++arrivals_[r->request_id];
      stamps_[r->request_id].push_back({r->send_utime, r->deadline_us});
    }
    Reply reply = Answer(*r);
    switch (script_(r->request_id, attempt)) {
      case Act::kDrop:
        return;
      case Act::kReplyTwice:
        Publish(reply);
        break;
      case Act::kOverloaded:
        reply = Reply{reply.request_id,
                      reply.client_id,
                      r->send_utime,
                      Reply::STATUS_REJECTED_OVERLOADED,
                      "busy",
                      0,
                      0,
                      0,
                      0,
                      {},
                      {}};
        break;
      case Act::kWrongRows:
        reply.rows -= 1;
        reply.omega.pop_back();
        reply.reward.pop_back();
        break;
      case Act::kBadRequest:
        reply = Reply{reply.request_id,
                      reply.client_id,
                      r->send_utime,
                      Reply::STATUS_BAD_REQUEST,
                      "no good",
                      0,
                      0,
                      0,
                      0,
                      {},
                      {}};
        break;
      case Act::kReplyAfter60ms:
        // from another thread, as a busy server would
        delayed_.emplace_back([this, reply] {
          std::this_thread::sleep_for(std::chrono::milliseconds(60));
          Publish(reply);
        });
        return;
      case Act::kReply:
        break;
    }
    Publish(reply);
  }
  ~FakeServer() {
    for (auto& t : delayed_) t.join();
  }
  int arrivals(int64_t id) {
    std::lock_guard<std::mutex> lock(mutex_);
    return arrivals_[id];
  }
  // (send_utime, deadline_us) of each arrival of a request, in order
  std::vector<std::pair<int64_t, int32_t>> stamps(int64_t id) {
    std::lock_guard<std::mutex> lock(mutex_);
    return stamps_[id];
  }

 private:
  void Publish(const Reply& reply) { lcm_.publish("EVB_REWARD_REPLY_" + reply.client_id, &reply); }
  lcm::LCM& lcm_;
  Script script_;
  std::mutex mutex_;
  std::map<int64_t, int> arrivals_;
  std::map<int64_t, std::vector<std::pair<int64_t, int32_t>>> stamps_;
  std::vector<std::thread> delayed_;
};

class RewardClientTest : public ::testing::Test {
 protected:
  std::unique_ptr<RewardClient> MakeClient(FakeServer::Script script, int max_in_flight = 8,
                                           int max_retry_ms = 40, int retry_ms = 10, int64_t max_request_bytes = 0,
                                           bool float32_rows = false) {
    fake_ = std::make_unique<FakeServer>(*lcm_, std::move(script));
    ClientConfig config;
    config.max_request_bytes = max_request_bytes;
    config.client_id = "test-client";
    config.retry_interval = std::chrono::milliseconds(retry_ms);
    config.max_retry_interval = std::chrono::milliseconds(max_retry_ms);
    config.deadline = std::chrono::milliseconds(3000);
    config.max_in_flight = max_in_flight;
    config.float32_rows = float32_rows;
    return std::make_unique<RewardClient>(lcm_, lcm_, config);
  }

  // rows with a recognisable content per (tag, row)
  static std::pair<RowMatrix, RowMatrix> Rows(int tag, int rows) {
    RowMatrix obs(rows, 3), act(rows, 2);
    for (int i = 0; i < rows; ++i) {
      obs.row(i) << tag * 1000.0 + i, 0.5, -1.0;
      act.row(i) << 0.25 * tag, 2.0;
    }
    return {obs, act};
  }

  static void ExpectScoresOf(const ScoreResult& r, int tag, int rows) {
    ASSERT_EQ(r.status, ScoreStatus::kOk) << r.error;
    ASSERT_EQ(r.omega.size(), rows);
    for (int i = 0; i < rows; ++i) {
      ASSERT_DOUBLE_EQ(r.reward[i], tag * 1000.0 + i) << "row " << i << " of tag " << tag;
      ASSERT_DOUBLE_EQ(r.omega[i], tag * 1000.0 + i + 0.5 - 1.0 + 0.25 * tag + 2.0);
    }
  }

  std::shared_ptr<lcm::LCM> lcm_ = std::make_shared<lcm::LCM>("memq://");
  std::unique_ptr<FakeServer> fake_;
};

TEST_F(RewardClientTest, ScoresSynchronously) {
  // a first retry only after 2 s: one attempt however loaded the machine
  auto dut = MakeClient([](int64_t, int) { return Act::kReply; }, 8, 2000, 2000);
  const auto [obs, act] = Rows(1, 5);
  const ScoreResult r = dut->Score("m", obs, act);
  ExpectScoresOf(r, 1, 5);
  EXPECT_EQ(r.attempts, 1);
  EXPECT_EQ(r.queue_us, 1);
  EXPECT_EQ(r.compute_us, 2);
  EXPECT_EQ(dut->stats().sent, 1);
  EXPECT_EQ(dut->stats().resent, 0);
}

TEST_F(RewardClientTest, LostRequestsAndRepliesAreRetried) {
  // the first two arrivals of every request vanish (a lost request, then a lost reply)
  auto dut = MakeClient([](int64_t, int attempt) { return attempt <= 2 ? Act::kDrop : Act::kReply; });
  const auto [obs, act] = Rows(2, 4);
  const ScoreResult r = dut->Score("m", obs, act);
  ExpectScoresOf(r, 2, 4);
  EXPECT_EQ(r.attempts, 3);
  EXPECT_EQ(fake_->arrivals(1), 3);
  EXPECT_EQ(dut->stats().resent, 2);
}

TEST_F(RewardClientTest, DuplicateAndLateRepliesAreDiscarded) {
  auto dut = MakeClient([](int64_t, int) { return Act::kReplyTwice; });
  for (int k = 0; k < 5; ++k) {
    const auto [obs, act] = Rows(k, 3);
    ExpectScoresOf(dut->Score("m", obs, act), k, 3);
  }
  // each second reply arrives for a finished request
  for (int spin = 0; spin < 100 && dut->stats().stale_replies < 5; ++spin)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  // (a slow reply may also have been retried: every reply but the five accepted is stale)
  EXPECT_GE(dut->stats().stale_replies, 5);
  EXPECT_EQ(dut->stats().stale_replies, dut->stats().replies - 5);
}

TEST_F(RewardClientTest, OverloadIsRiddenOutWithBackoff) {
  auto dut = MakeClient([](int64_t, int attempt) { return attempt <= 3 ? Act::kOverloaded : Act::kReply; });
  const auto [obs, act] = Rows(3, 2);
  const ScoreResult r = dut->Score("m", obs, act);
  ExpectScoresOf(r, 3, 2);
  EXPECT_EQ(r.overloaded_replies, 3);
  EXPECT_EQ(r.attempts, 4);
}

TEST_F(RewardClientTest, MismatchedRepliesAreNeverHandedOut) {
  auto dut = MakeClient([](int64_t, int attempt) { return attempt == 1 ? Act::kWrongRows : Act::kReply; });
  const auto [obs, act] = Rows(4, 6);
  const ScoreResult r = dut->Score("m", obs, act);
  ExpectScoresOf(r, 4, 6);
  EXPECT_EQ(dut->stats().malformed_replies, 1);
}

TEST_F(RewardClientTest, EachAttemptCarriesItsSendTimeAndTheTimeLeft) {
  // a 1 s deadline; the first three arrivals are dropped, so the fourth attempt is answered
  auto dut = MakeClient([](int64_t, int attempt) { return attempt <= 3 ? Act::kDrop : Act::kReply; });
  const auto [obs, act] = Rows(4, 2);
  const ScoreResult r = dut->Score("m", obs, act, std::chrono::milliseconds(1000));
  ExpectScoresOf(r, 4, 2);
  const auto stamps = fake_->stamps(1);
  ASSERT_EQ(stamps.size(), 4u);
  EXPECT_LE(stamps[0].second, 1000000);
  EXPECT_GT(stamps[0].second, 900000);
  for (size_t k = 1; k < stamps.size(); ++k) {
    // a later send, and less time left by about the time between the sends (the two are read off
    // different clocks a few instructions apart, so a preempted thread can put them a little
    // apart; a resend that kept the first budget would have spent nothing)
    const int64_t between = stamps[k].first - stamps[0].first;
    const int64_t spent = int64_t{stamps[0].second} - stamps[k].second;
    EXPECT_GT(between, 0) << "attempt " << k + 1;
    EXPECT_GT(spent, 0) << "attempt " << k + 1;
    EXPECT_NEAR(static_cast<double>(spent), static_cast<double>(between), 10000.0) << "attempt " << k + 1;
  }
}

TEST_F(RewardClientTest, RetransmissionTimeoutLearnsASlowServer) {
  // every reply takes 60 ms; the first request is resent (10 ms floor) before its reply arrives,
  // after which the timeout covers the round trip and later requests go out once
  auto dut = MakeClient([](int64_t, int) { return Act::kReplyAfter60ms; }, 8, 1000);
  const auto [obs, act] = Rows(9, 2);
  const ScoreResult first = dut->Score("m", obs, act);
  ExpectScoresOf(first, 9, 2);
  EXPECT_GT(first.attempts, 1);
  EXPECT_GE(dut->stats().rto_ms, 60.0);
  // with the 10 ms floor each would take 3 or more attempts; with the learned timeout one (a
  // second only when the machine stalls the reply past it, so one of the three is allowed that)
  int single = 0;
  for (int k = 0; k < 3; ++k) {
    const ScoreResult r = dut->Score("m", obs, act);
    ExpectScoresOf(r, 9, 2);
    EXPECT_LE(r.attempts, 2) << "request " << k << ", rto " << dut->stats().rto_ms << " ms";
    single += r.attempts == 1;
  }
  EXPECT_GE(single, 2) << "rto " << dut->stats().rto_ms << " ms";
}

TEST_F(RewardClientTest, ServerErrorsAreTypedResults) {
  // a 2 s resend interval: a busy machine's late reply is not taken for a retry (a client that
  // retried a terminal reply would still send a second attempt, 2 s later)
  auto dut = MakeClient([](int64_t, int) { return Act::kBadRequest; }, 8, 2000, 2000);
  const auto [obs, act] = Rows(5, 2);
  const ScoreResult r = dut->Score("m", obs, act);
  EXPECT_EQ(r.status, ScoreStatus::kBadRequest);
  EXPECT_EQ(r.error, "no good");
  EXPECT_EQ(r.attempts, 1);  // terminal: not retried
}

TEST_F(RewardClientTest, DeadlineEndsARequestNobodyAnswers) {
  auto dut = MakeClient([](int64_t, int) { return Act::kDrop; });
  const auto [obs, act] = Rows(6, 2);
  const auto called = std::chrono::steady_clock::now();
  const ScoreResult r = dut->Score("m", obs, act, std::chrono::milliseconds(150));
  const double call_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - called).count();
  EXPECT_EQ(r.status, ScoreStatus::kDeadlineExceeded);
  EXPECT_GE(r.attempts, 2);  // resent after 10 ms, then about 20 and 40 ms apart
  EXPECT_NE(r.error.find("attempts"), std::string::npos) << r.error;
  // not given up before the deadline, counted from the call; the reported latency counts from
  // the first send (after the checks and the encoding), so it is a little shorter than the call
  EXPECT_GE(call_us, 150e3);
  EXPECT_GT(r.latency_us, 140e3);
  EXPECT_LE(r.latency_us, call_us);
  EXPECT_EQ(dut->stats().deadline_exceeded, 1);
}

TEST_F(RewardClientTest, BadArgumentsAreRefusedBeforeSending) {
  auto dut = MakeClient([](int64_t, int) { return Act::kReply; });
  RowMatrix obs = RowMatrix::Zero(3, 2), act = RowMatrix::Zero(2, 1);
  EXPECT_EQ(dut->Score("m", obs, act).status, ScoreStatus::kInvalidArgument);
  act = RowMatrix::Zero(3, 1);
  EXPECT_EQ(dut->Score("", obs, act).status, ScoreStatus::kInvalidArgument);
  obs(1, 1) = std::numeric_limits<double>::quiet_NaN();
  const ScoreResult r = dut->Score("m", obs, act);
  EXPECT_EQ(r.status, ScoreStatus::kInvalidArgument);
  EXPECT_NE(r.error.find("non-finite"), std::string::npos);
  EXPECT_EQ(dut->stats().sent, 0);
  // with float32 rows, a value float32 cannot hold is named before anything is sent
  auto f32 = MakeClient([](int64_t, int) { return Act::kReply; }, 8, 40, 10, 0, /*float32_rows=*/true);
  obs(1, 1) = 1e300;
  const ScoreResult big = f32->Score("m", obs, act);
  EXPECT_EQ(big.status, ScoreStatus::kInvalidArgument);
  EXPECT_NE(big.error.find("beyond float32's range"), std::string::npos) << big.error;
  EXPECT_EQ(f32->stats().sent, 0);
}

TEST_F(RewardClientTest, InFlightRequestsAreBounded) {
  // nothing is answered until the test lets it: the third request finds no slot
  std::atomic<bool> answer{false};
  auto dut = MakeClient([&](int64_t, int) { return answer ? Act::kReply : Act::kDrop; }, 2);
  const auto [obs, act] = Rows(7, 1);
  auto a = dut->ScoreAsync("m", obs, act);
  auto b = dut->ScoreAsync("m", obs, act);
  const ScoreResult c = dut->Score("m", obs, act, std::chrono::milliseconds(100));
  EXPECT_EQ(c.status, ScoreStatus::kDeadlineExceeded);
  EXPECT_NE(c.error.find("in-flight slot"), std::string::npos) << c.error;
  EXPECT_EQ(dut->stats().sent, 2);
  answer = true;
  ExpectScoresOf(a.get(), 7, 1);
  ExpectScoresOf(b.get(), 7, 1);
}

TEST_F(RewardClientTest, CallbacksRunOnceAndPendingRequestsCloseWithTheClient) {
  std::atomic<int> calls{0};
  ScoreStatus last = ScoreStatus::kOk;
  {
    auto dut = MakeClient([](int64_t, int) { return Act::kDrop; });
    const auto [obs, act] = Rows(8, 1);
    dut->ScoreAsync(
        "m", obs, act,
        [&](ScoreResult r) {
          last = r.status;
          ++calls;
        },
        std::chrono::milliseconds(60000));
  }
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(last, ScoreStatus::kClosed);
}

TEST_F(RewardClientTest, SeveralCallerThreadsOverALossyServerEachGetTheirOwnRows) {
  // seeded loss and duplication per (request, attempt)
  auto dut = MakeClient(
      [](int64_t id, int attempt) {
        std::mt19937_64 rng(static_cast<uint64_t>(id) * 7919 + static_cast<uint64_t>(attempt));
        const double u = std::uniform_real_distribution<double>(0, 1)(rng);
        if (attempt < 4 && u < 0.3) return Act::kDrop;
        if (u < 0.5) return Act::kReplyTwice;
        return Act::kReply;
      },
      4);
  const int threads = 4, per_thread = 15;
  std::vector<std::thread> callers;
  std::atomic<int> good{0};
  for (int t = 0; t < threads; ++t) {
    callers.emplace_back([&, t] {
      for (int k = 0; k < per_thread; ++k) {
        const int tag = t * 100 + k;
        const auto [obs, act] = Rows(tag, 1 + k % 7);
        const ScoreResult r = dut->Score("m", obs, act);
        ExpectScoresOf(r, tag, 1 + k % 7);
        if (r.ok()) ++good;
      }
    });
  }
  for (auto& c : callers) c.join();
  EXPECT_EQ(good, threads * per_thread);
  EXPECT_GT(dut->stats().resent, 0);
  EXPECT_GT(dut->stats().stale_replies, 0);
}

// a callback that sends the next call (a closed loop on the client's own thread) with every
// slot taken: waiting there for a slot would block the thread that frees them (the call would
// fail at its deadline, "no in-flight slot"); it waits in line instead and is sent in order
TEST_F(RewardClientTest, ACallbackMaySendMoreRequestsThanThereAreFreeSlots) {
  // one slot; a call of 1000 rows is three pieces (16384-byte requests), so each chained call
  // needs three sends through the one slot
  auto dut = MakeClient([](int64_t, int) { return Act::kReply; }, 1, 40, 10, 16384);
  const auto [obs, act] = Rows(5, 1000);
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<ScoreResult> results;
  const int calls = 4;
  std::function<void(ScoreResult)> next = [&](ScoreResult r) {
    bool more = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      results.push_back(std::move(r));
      more = static_cast<int>(results.size()) < calls;
    }
    cv.notify_all();
    if (more) dut->ScoreAsync("m", obs, act, next);  // on the client's thread
  };
  dut->ScoreAsync("m", obs, act, next);
  bool all = false;
  {
    std::unique_lock<std::mutex> lock(mutex);
    all = cv.wait_for(lock, std::chrono::seconds(20), [&] { return static_cast<int>(results.size()) == calls; });
  }
  const ClientStats stats = dut->stats();
  dut.reset();  // its thread may still be returning from the last callback
  ASSERT_TRUE(all) << results.size() << " of " << calls << " calls finished";
  for (const ScoreResult& r : results) ExpectScoresOf(r, 5, 1000);
  EXPECT_EQ(stats.pieces, 3 * calls);
  EXPECT_EQ(stats.deadline_exceeded, 0);
}

// rows of 5 doubles are 40 bytes: 16384 bytes hold 409 of them
TEST_F(RewardClientTest, ALargeCallIsSentInPiecesThatFitAndReassembledInOrder) {
  auto dut = MakeClient([](int64_t, int) { return Act::kReply; }, 8, 40, 10, 16384);
  const auto [obs, act] = Rows(3, 1000);
  const ScoreResult r = dut->Score("m", obs, act);
  ExpectScoresOf(r, 3, 1000);
  EXPECT_EQ(dut->stats().pieces, 3);  // 334 + 333 + 333 rows
  EXPECT_EQ(dut->stats().sent, 3);
  for (int64_t id = 1; id <= 3; ++id) EXPECT_GE(fake_->arrivals(id), 1);  // each piece its own request (a slow build may resend)
  // a small call is one request
  const auto [o2, a2] = Rows(4, 100);
  ExpectScoresOf(dut->Score("m", o2, a2), 4, 100);
  EXPECT_EQ(dut->stats().pieces, 3);
}

TEST_F(RewardClientTest, PiecesShrinkWhenTheirSendsAreLostAndTheCallStillSucceeds) {
  // every first send is lost (a message too big for a busy server's buffer), its retry answered
  auto dut = MakeClient([](int64_t, int attempt) { return attempt == 1 ? Act::kDrop : Act::kReply; }, 8, 40, 10,
                        65536);
  const auto [obs, act] = Rows(5, 5000);
  ExpectScoresOf(dut->Score("m", obs, act), 5, 5000);
  const ClientStats s = dut->stats();
  EXPECT_EQ(s.pieces, 4);  // 65536 / 40 = 1638 rows a piece at first
  EXPECT_EQ(s.piece_shrinks, 2);  // 64 KB -> 32 KB -> 16 KB, the floor
  EXPECT_EQ(s.piece_bytes, 16384);
  // the next call goes in the smaller pieces
  const auto [o2, a2] = Rows(6, 1000);
  ExpectScoresOf(dut->Score("m", o2, a2), 6, 1000);
  EXPECT_EQ(dut->stats().pieces, 4 + 3);
}

TEST_F(RewardClientTest, TheServersStatusSetsThePieceSize) {
  auto dut = MakeClient([](int64_t, int) { return Act::kReply; });
  // what a server whose kernel granted a small buffer says it holds
  evblcm::server_status status{};
  status.server_id = "s";
  status.max_request_bytes = 20000;  // 500 rows of 40 bytes
  lcm_->publish("EVB_REWARD_STATUS", &status);
  for (int i = 0; i < 100 && dut->stats().piece_bytes != 20000; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(dut->stats().piece_bytes, 20000);
  const auto [obs, act] = Rows(7, 1000);
  ExpectScoresOf(dut->Score("m", obs, act), 7, 1000);
  EXPECT_EQ(dut->stats().pieces, 2);
}

}  // namespace
}  // namespace evb::client
