// The server's many-client side in process over memq://: a version-1 request is still answered
// bit for bit, priority and group are checked, the status lists each client (or group) with its
// counters, a request past its deadline is answered DEADLINE_EXCEEDED unscored, and a keyed
// server's status is sealed.
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>

#include <gtest/gtest.h>

#include "evblcm/reward_request_v1.hpp"
#include "evblcm/reward_request_v2.hpp"
#include "evblcm/reward_request_v3.hpp"
#include "evblcm/reward_request_v4.hpp"
#include "protocol/channel.h"
#include "server/request_handler.h"
#include "server/reward_server.h"
#include "tests/support/expert_data.h"
#include "tests/support/requests.h"
#include "tests/support/scratch_dir.h"

namespace evb::server {
namespace {

using Reply = evblcm::reward_reply;
using namespace std::chrono_literals;

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

class TenantsServerTest : public ::testing::Test {
 protected:
  testing_support::ScratchDir scratch_{"tenants_server_test_"};
  void SetUp() override {
    const testing_support::ExpertRows e = testing_support::LoadExpert("Hopper", 1000);
    obs_ = e.obs;
    act_ = e.act;
    const std::string path = scratch_.File("hopper.model");
    testing_support::SaveSmallEvbModel(e, path);
    models_.Load("hopper", path);
    ASSERT_TRUE(lcm_.good());
  }

  // collects the replies of the given client ids
  void Listen(const std::vector<std::string>& clients) {
    for (const auto& c : clients) lcm_.subscribe("EVB_REWARD_REPLY_" + c, &TenantsServerTest::OnReply, this);
  }
  void OnReply(const lcm::ReceiveBuffer*, const std::string&, const Reply* r) {
    std::lock_guard<std::mutex> lock(mutex_);
    replies_[{r->client_id, r->request_id}] = *r;
    cv_.notify_all();
  }
  bool WaitFor(size_t n) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, 20s, [&] { return replies_.size() >= n; });
  }
  Reply At(const std::string& client, int64_t id) {
    std::lock_guard<std::mutex> lock(mutex_);
    return replies_.at({client, id});
  }

  // the reply to (client, id) is OK with the bits of `now` scored offline
  void ExpectScoredAs(const std::string& client, int64_t id, const evblcm::reward_request& now) {
    const Reply r = At(client, id);
    ASSERT_EQ(r.status, Reply::STATUS_OK) << r.error;
    const Reply expected = ScoreRequest(now, *models_.Find("hopper"));
    EXPECT_EQ(r.omega, expected.omega);
    EXPECT_EQ(r.reward, expected.reward);
  }

  // the reply to (client, id) is BAD_REQUEST with an error naming `what`
  void ExpectBadRequestNaming(const std::string& client, int64_t id, const std::string& what) {
    const Reply r = At(client, id);
    EXPECT_EQ(r.status, Reply::STATUS_BAD_REQUEST) << r.error;
    EXPECT_NE(r.error.find(what), std::string::npos) << r.error;
  }

  evblcm::reward_request Request(const std::string& client, int64_t id, int first, int rows) const {
    return testing_support::MakeRequest(obs_, act_, id, client, "hopper", first, rows);
  }

  RowMatrix obs_, act_;
  ModelStore models_;
  lcm::LCM lcm_{"memq://"};
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::pair<std::string, int64_t>, Reply> replies_;
};

// an older version's message with the fields every version has, from a current request
template <typename Old>
Old OlderRequest(const evblcm::reward_request& now) {
  Old old;
  old.request_id = now.request_id;
  old.client_id = now.client_id;
  old.send_utime = now.send_utime;
  old.deadline_us = now.deadline_us;
  old.model = now.model;
  old.rows = now.rows;
  old.obs_dim = now.obs_dim;
  old.act_dim = now.act_dim;
  old.obs_len = now.obs_len;
  old.obs = now.obs;
  old.act_len = now.act_len;
  old.act = now.act;
  return old;
}

TEST_F(TenantsServerTest, AVersionOneRequestIsStillAnsweredBitForBit) {
  Listen({"old"});
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  // an older client's message: the version-1 type, without priority and group
  const evblcm::reward_request now = Request("old", 7, 100, 64);
  const auto v1 = OlderRequest<evblcm::reward_request_v1>(now);
  ASSERT_NE(evblcm::reward_request_v1::getHash(), evblcm::reward_request::getHash());
  lcm_.publish("EVB_REWARD_REQUEST", &v1);
  ASSERT_TRUE(WaitFor(1));
  dut.Stop();
  ExpectScoredAs("old", 7, now);
  EXPECT_EQ(dut.counters().decode_errors, 0);
  // it counts as its own client, at bulk priority
  const auto status = dut.Status();
  ASSERT_EQ(status.num_tenants, 1);
  EXPECT_EQ(status.tenants[0].name, "old");
  EXPECT_EQ(status.protocol_version, 5);
}

TEST_F(TenantsServerTest, AVersionTwoRequestIsStillAnsweredBitForBitWithItsPriorityAndGroup) {
  Listen({"old2"});
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  // a client of the build before reply ports: the version-2 type
  const evblcm::reward_request now = Request("old2", 8, 200, 48);
  auto v2 = OlderRequest<evblcm::reward_request_v2>(now);
  v2.priority = 1;
  v2.group = "learner-old";
  ASSERT_NE(evblcm::reward_request_v2::getHash(), evblcm::reward_request::getHash());
  ASSERT_NE(evblcm::reward_request_v2::getHash(), evblcm::reward_request_v1::getHash());
  lcm_.publish("EVB_REWARD_REQUEST", &v2);
  ASSERT_TRUE(WaitFor(1));
  dut.Stop();
  ExpectScoredAs("old2", 8, now);  // on the shared reply instance: the old client listens there
  EXPECT_EQ(dut.counters().decode_errors, 0);
  const auto status = dut.Status();
  ASSERT_EQ(status.num_tenants, 1);
  EXPECT_EQ(status.tenants[0].name, "learner-old");  // its group kept
}

TEST_F(TenantsServerTest, AVersionThreeRequestIsStillAnsweredBitForBitWithItsPortPriorityAndGroup) {
  Listen({"old3"});
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  // a client of the build before reply groups: the version-3 type
  const evblcm::reward_request now = Request("old3", 9, 300, 40);
  auto v3 = OlderRequest<evblcm::reward_request_v3>(now);
  v3.priority = 2;
  v3.group = "learner-3";
  v3.reply_port = 40123;  // memq: no lanes, the shared instance
  ASSERT_NE(evblcm::reward_request_v3::getHash(), evblcm::reward_request::getHash());
  ASSERT_NE(evblcm::reward_request_v3::getHash(), evblcm::reward_request_v2::getHash());
  lcm_.publish("EVB_REWARD_REQUEST", &v3);
  ASSERT_TRUE(WaitFor(1));
  dut.Stop();
  ExpectScoredAs("old3", 9, now);
  EXPECT_EQ(dut.counters().decode_errors, 0);
  EXPECT_EQ(dut.counters().bad_request, 0);
  const auto status = dut.Status();
  ASSERT_EQ(status.num_tenants, 1);
  EXPECT_EQ(status.tenants[0].name, "learner-3");
}

TEST_F(TenantsServerTest, AVersionFourRequestIsStillAnsweredBitForBitWithItsGroupAndPort) {
  Listen({"old4", "new5"});
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  // a client of the build before float32 rows: the version-4 type
  const evblcm::reward_request now = Request("old4", 10, 400, 40);
  auto v4 = OlderRequest<evblcm::reward_request_v4>(now);
  v4.priority = 1;
  v4.group = "learner-4";
  v4.reply_port = 0;
  v4.reply_group = "";
  ASSERT_NE(evblcm::reward_request_v4::getHash(), evblcm::reward_request::getHash());
  ASSERT_NE(evblcm::reward_request_v4::getHash(), evblcm::reward_request_v3::getHash());
  lcm_.publish("EVB_REWARD_REQUEST", &v4);
  // and a current one with float32 rows, through the server: offline scoring of those rows
  const evblcm::reward_request f32 = testing_support::WithFloat32Rows(Request("new5", 11, 400, 40));
  lcm_.publish("EVB_REWARD_REQUEST", &f32);
  ASSERT_TRUE(WaitFor(2));
  dut.Stop();
  ExpectScoredAs("old4", 10, now);
  ExpectScoredAs("new5", 11, f32);
  EXPECT_NE(At("new5", 11).omega, At("old4", 10).omega);  // the rows were rounded: not the float64 bits
  EXPECT_EQ(dut.counters().decode_errors, 0);
  EXPECT_EQ(dut.counters().bad_request, 0);
}

TEST_F(TenantsServerTest, AReplyGroupWithoutAPortOrNotAMulticastGroupIsABadRequest) {
  Listen({"c"});
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  const std::vector<std::pair<std::string, int>> cases = {
      {"239.255.77.3", 0}, {"10.0.0.1", 41000}, {"224.0.0.5", 41000}, {"not-an-address", 41000}};
  int64_t id = 1;
  for (const auto& [group, port] : cases) {
    auto r = Request("c", id++, 0, 4);
    r.reply_group = group;
    r.reply_port = port;
    lcm_.publish("EVB_REWARD_REQUEST", &r);
  }
  ASSERT_TRUE(WaitFor(4));
  dut.Stop();
  ExpectBadRequestNaming("c", 1, "needs a reply_port");
  ExpectBadRequestNaming("c", 2, "10.0.0.1 is not a multicast address");
  ExpectBadRequestNaming("c", 3, "link-local");
  ExpectBadRequestNaming("c", 4, "'not-an-address' is not an IPv4 address");
  EXPECT_EQ(dut.counters().bad_request, 4);
}

TEST_F(TenantsServerTest, AReplyPortOutOfRangeOrTheRequestPortIsABadRequest) {
  Listen({"c"});
  ServerConfig config;
  config.request_url = "udpm://239.255.76.67:24000?ttl=0";  // only its port is read: 24000
  RewardServer dut(lcm_, lcm_, models_, config);
  dut.Start();
  auto negative = Request("c", 1, 0, 4);
  negative.reply_port = -5;
  auto too_big = Request("c", 2, 0, 4);
  too_big.reply_port = 70000;
  auto request_port = Request("c", 3, 0, 4);
  request_port.reply_port = 24000;
  for (auto* r : {&negative, &too_big, &request_port}) lcm_.publish("EVB_REWARD_REQUEST", r);
  ASSERT_TRUE(WaitFor(3));
  dut.Stop();
  // answered on the shared reply instance (memq here), naming the port
  ExpectBadRequestNaming("c", 1, "reply_port -5");
  ExpectBadRequestNaming("c", 2, "reply_port 70000");
  ExpectBadRequestNaming("c", 3, "request port");
}

TEST_F(TenantsServerTest, ABadPriorityOrGroupIsABadRequest) {
  Listen({"c"});
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  auto bad_priority = Request("c", 1, 0, 4);
  bad_priority.priority = 3;
  auto bad_group = Request("c", 2, 0, 4);
  bad_group.group = "no spaces allowed";
  lcm_.publish("EVB_REWARD_REQUEST", &bad_priority);
  lcm_.publish("EVB_REWARD_REQUEST", &bad_group);
  ASSERT_TRUE(WaitFor(2));
  dut.Stop();
  ExpectBadRequestNaming("c", 1, "priority 3");
  ExpectBadRequestNaming("c", 2, "group");
}

TEST_F(TenantsServerTest, TheStatusListsEachClientOrGroupWithItsCounters) {
  Listen({"w1", "w2", "eval"});
  RewardServer dut(lcm_, lcm_, models_, ServerConfig{});
  dut.Start();
  // two workers of one learner share a group; an evaluator is its own client
  for (int k = 0; k < 3; ++k) {
    auto a = Request("w1", k, 10 * k, 10);
    a.group = "learner-A";
    auto b = Request("w2", k, 10 * k, 20);
    b.group = "learner-A";
    auto e = Request("eval", k, 10 * k, 5);
    e.priority = 1;
    lcm_.publish("EVB_REWARD_REQUEST", &a);
    lcm_.publish("EVB_REWARD_REQUEST", &b);
    lcm_.publish("EVB_REWARD_REQUEST", &e);
  }
  ASSERT_TRUE(WaitFor(9));
  dut.Stop();
  const auto s = dut.Status();
  std::map<std::string, evblcm::tenant_status> by;
  for (const auto& t : s.tenants) by[t.name] = t;
  ASSERT_EQ(by.size(), 2u);
  EXPECT_EQ(by.at("learner-A").requests, 6);
  EXPECT_EQ(by.at("learner-A").rows, 3 * (10 + 20));
  EXPECT_EQ(by.at("eval").requests, 3);
  EXPECT_EQ(by.at("eval").rows, 15);
  EXPECT_EQ(by.at("eval").in_flight, 0);
  EXPECT_GT(by.at("eval").latency_p99_us, 0);
  EXPECT_EQ(s.tenants[0].name, "learner-A");  // the busiest first
}

TEST_F(TenantsServerTest, ARequestPastItsDeadlineIsAnsweredUnscoredAndCounted) {
  Listen({"late", "fine"});
  ServerConfig config;
  config.batching.workers = 1;
  config.batching.max_queue_delay_us = 300'000;  // a lone request waits 300 ms for company
  RewardServer dut(lcm_, lcm_, models_, config);
  dut.Start();
  auto late = Request("late", 1, 0, 8);
  late.send_utime = NowMicros();
  late.deadline_us = 20'000;  // expires while it waits
  auto fine = Request("fine", 1, 8, 8);
  fine.send_utime = NowMicros();
  fine.deadline_us = 10'000'000;
  lcm_.publish("EVB_REWARD_REQUEST", &late);
  lcm_.publish("EVB_REWARD_REQUEST", &fine);
  ASSERT_TRUE(WaitFor(2));
  dut.Stop();
  EXPECT_EQ(At("late", 1).status, Reply::STATUS_DEADLINE_EXCEEDED) << At("late", 1).error;
  EXPECT_EQ(At("late", 1).rows, 0);
  EXPECT_EQ(At("fine", 1).status, Reply::STATUS_OK);
  EXPECT_EQ(dut.counters().deadline_expired, 1);
  EXPECT_EQ(dut.counters().rows, 8);  // only the live request's rows were scored
}

TEST_F(TenantsServerTest, AKeyedServerSealsItsStatus) {
  ServerConfig config;
  config.auth_key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromBytes(std::string(32, 'k')));
  config.status_period_ms = 0;  // only at start and stop
  std::optional<evblcm::server_status> open_with_key, open_without;
  std::string refused;
  // the status on an LCM of its own, pumped only here (the server's dispatch thread pumps lcm_:
  // two threads handling one memq instance race for its notifications and one blocks)
  lcm::LCM status_lcm("memq://");
  protocol::Channel<evblcm::server_status> keyed(status_lcm, "EVB_REWARD_STATUS",
                                                 protocol::KeyedOptions(config.auth_key, 10s));
  protocol::Channel<evblcm::server_status> keyless(status_lcm, "EVB_REWARD_STATUS");
  keyed.Subscribe([&](evblcm::server_status&& s) { open_with_key = std::move(s); });
  keyless.Subscribe([&](evblcm::server_status&& s) { open_without = std::move(s); },
                    [&](const protocol::Rejection& r) { refused = r.detail; });
  RewardServer dut(lcm_, status_lcm, models_, config);
  dut.Start();
  for (int i = 0; i < 20 && !open_with_key; ++i) status_lcm.handleTimeout(50);
  dut.Stop();
  ASSERT_TRUE(open_with_key.has_value());
  EXPECT_EQ(open_with_key->num_models, 1);
  EXPECT_FALSE(open_without.has_value());
  EXPECT_NE(refused.find("sealed_but_no_key"), std::string::npos) << refused;
}

}  // namespace
}  // namespace evb::server
