// The server's LCM loop in process over memq://: replies equal ScoreRequest, bad requests get
// their error reply, garbage and other types on the request channel do not stop it.
#include "server/reward_server.h"
#include "server/server_app.h"

#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <sstream>

#include <gtest/gtest.h>

#include "core/fit.h"
#include "io/model_file.h"
#include "core/check.h"
#include "io/npy.h"
#include "tests/support/expert_data.h"
#include "tests/support/requests.h"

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
  void SetUp() override {
    const testing_support::ExpertRows e = testing_support::LoadExpert("Walker2d", 1000);
    obs_ = e.obs;
    act_ = e.act;
    const std::string path = ::testing::TempDir() + "reward_server_test_" + std::to_string(::getpid()) + ".model";
    testing_support::SaveSmallEvbModel(e, path);
    models_.Load("walker", path);
    ASSERT_TRUE(lcm_.good());
    lcm_.subscribe("EVB_REWARD_REPLY_t1", &ReplyCollector::Handle, &collector_);
  }

  evblcm::reward_request Request(int64_t id, int first, int rows) const {
    return testing_support::MakeRequest(obs_, act_, id, "t1", "walker", first, rows);
  }

  RowMatrix obs_, act_;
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
  EXPECT_EQ(c.errors, 4);  // junk, wrong type, NaN, unknown model
}

TEST_F(RewardServerTest, OverloadIsAnsweredNotDropped) {
  ServerConfig config;
  config.max_in_flight = 1;
  RewardServer dut(lcm_, lcm_, models_, config);
  dut.Start();
  const int n = 40;
  for (int k = 0; k < n; ++k) {
    const auto r = Request(k, 0, 1000);
    lcm_.publish("EVB_REWARD_REQUEST", &r);
  }
  ASSERT_TRUE(collector_.WaitFor(n));
  dut.Stop();
  int ok = 0, rejected = 0;
  for (const auto& [id, reply] : collector_.replies()) {
    if (reply.status == Reply::STATUS_OK) ++ok;
    if (reply.status == Reply::STATUS_REJECTED_OVERLOADED) ++rejected;
  }
  EXPECT_EQ(ok + rejected, n);  // every request answered, one way or the other
  EXPECT_GE(ok, 1);
  EXPECT_EQ(dut.counters().rejected_overloaded, rejected);
}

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

TEST(RewardServerAppTest, RepliesGoToTheNextPort) {
  EXPECT_EQ(ReplyUrlFor("udpm://239.255.76.67:7667?ttl=0"), "udpm://239.255.76.67:7668?ttl=0");
  EXPECT_EQ(ReplyUrlFor("udpm://239.255.76.67:17000"), "udpm://239.255.76.67:17001");
  EXPECT_EQ(ReplyUrlFor("memq://"), "memq://");
  EXPECT_THROW(ReplyUrlFor("udpm://239.255.76.67"), InputError);
  EXPECT_THROW(ReplyUrlFor("udpm://239.255.76.67:x?ttl=0"), InputError);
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
