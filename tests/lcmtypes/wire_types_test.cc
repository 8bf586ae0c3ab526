// The generated wire types: encode / decode round trips, and what decode does with the wrong
// type or a truncated buffer (the server must check both itself; see lcm-1.3.1 notes).
#include <lcm/lcm-cpp.hpp>

#include <vector>

#include <gtest/gtest.h>

#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "evblcm/server_status.hpp"

namespace evb {
namespace {

evblcm::reward_request MakeRequest() {
  evblcm::reward_request r{};
  r.request_id = 42;
  r.client_id = "worker-3";
  r.send_utime = 1234567;
  r.deadline_us = 50000;
  r.model = "hopper";
  r.rows = 2;
  r.obs_dim = 3;
  r.act_dim = 1;
  r.obs = {1, 2, 3, 4, 5, 6};
  r.obs_len = 6;
  r.act = {-1, 1};
  r.act_len = 2;
  return r;
}

template <typename T>
std::vector<uint8_t> Encode(const T& msg) {
  std::vector<uint8_t> buf(msg.getEncodedSize());
  EXPECT_EQ(msg.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

TEST(WireTypesTest, RequestRoundTrips) {
  const evblcm::reward_request r = MakeRequest();
  const std::vector<uint8_t> buf = Encode(r);
  evblcm::reward_request back;
  ASSERT_EQ(back.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  EXPECT_EQ(back.request_id, 42);
  EXPECT_EQ(back.client_id, "worker-3");
  EXPECT_EQ(back.model, "hopper");
  EXPECT_EQ(back.obs, r.obs);
  EXPECT_EQ(back.act, r.act);
}

TEST(WireTypesTest, ReplyAndStatusRoundTrip) {
  evblcm::reward_reply reply;
  reply.request_id = 7;
  reply.client_id = "c";
  reply.status = evblcm::reward_reply::STATUS_REJECTED_OVERLOADED;
  reply.error = "queue full";
  reply.rows = 1;
  reply.omega = {0.5};
  reply.reward = {0.9};
  const std::vector<uint8_t> buf = Encode(reply);
  evblcm::reward_reply back;
  ASSERT_GT(back.decode(buf.data(), 0, static_cast<int>(buf.size())), 0);
  EXPECT_EQ(back.status, evblcm::reward_reply::STATUS_REJECTED_OVERLOADED);
  EXPECT_EQ(back.error, "queue full");
  EXPECT_EQ(back.reward, std::vector<double>{0.9});

  evblcm::server_status status{};  // value-initialised: every count field 0 (lcm-gen loops over them)
  status.server_id = "s";
  status.num_models = 1;
  status.models.resize(1);
  status.models[0].name = "hopper";
  status.models[0].estimator = "evb";
  status.models[0].obs_dim = 11;
  status.models[0].act_dim = 3;
  status.models[0].tau = 0.1;
  const std::vector<uint8_t> sbuf = Encode(status);
  evblcm::server_status sback;
  ASSERT_GT(sback.decode(sbuf.data(), 0, static_cast<int>(sbuf.size())), 0);
  EXPECT_EQ(sback.models[0].estimator, "evb");
}

TEST(WireTypesTest, WrongTypeAndTruncationFailToDecode) {
  const std::vector<uint8_t> buf = Encode(MakeRequest());
  evblcm::reward_reply as_reply;
  EXPECT_LT(as_reply.decode(buf.data(), 0, static_cast<int>(buf.size())), 0);  // fingerprint differs
  evblcm::reward_request cut;
  EXPECT_LT(cut.decode(buf.data(), 0, static_cast<int>(buf.size()) - 5), 0);
}

class Receiver {
 public:
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const evblcm::reward_request* msg) {
    received.push_back(*msg);
  }
  std::vector<evblcm::reward_request> received;
};

TEST(WireTypesTest, PublishesOverMemq) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  Receiver receiver;
  lcm.subscribe("EVB_TEST_REQUEST", &Receiver::Handle, &receiver);
  const evblcm::reward_request r = MakeRequest();
  ASSERT_EQ(lcm.publish("EVB_TEST_REQUEST", &r), 0);
  ASSERT_GT(lcm.handleTimeout(1000), 0);
  ASSERT_EQ(receiver.received.size(), 1u);
  EXPECT_EQ(receiver.received[0].obs, r.obs);
}

}  // namespace
}  // namespace evb
