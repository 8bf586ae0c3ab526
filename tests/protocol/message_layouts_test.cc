// The field lists of protocol/message_layouts.h against lcm-gen: each encodes a message exactly as
// lcm-gen does (so a field added, moved or retyped in a .lcm file fails here), field offsets and
// patches land on the right bytes, and the server's counter table covers the status message.
#include "protocol/message_layouts.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "protocol/channel.h"
#include "protocol/decoders.h"
#include "protocol/server_counters.h"

namespace evb::protocol {
namespace {

evblcm::reward_request Request(const std::string& client_id) {
  evblcm::reward_request r{};
  r.request_id = 0x0102030405060708;
  r.client_id = client_id;
  r.send_utime = -77;
  r.deadline_us = 1234567;
  r.model = "hopper";
  r.rows = 2;
  r.obs_dim = 3;
  r.act_dim = 1;
  r.obs = {0.5, -1.25, 3e-300, 7, 8, -9};
  r.obs_len = 6;
  r.act = {1e10, -0.0};
  r.act_len = 2;
  r.priority = 2;
  r.group = "learner-7";
  r.reply_port = 40123;
  r.reply_group = "239.255.77.3";
  return r;
}

evblcm::reward_reply Reply() {
  evblcm::reward_reply r{};
  r.request_id = -3;
  r.client_id = "c";
  r.request_send_utime = 99;
  r.status = evblcm::reward_reply::STATUS_TOO_LARGE;
  r.error = "why";
  r.server_utime = 1;
  r.queue_us = -2;
  r.compute_us = 3;
  r.rows = 3;
  r.omega = {1, 2, 3};
  r.reward = {0.5, 0.25, 0.125};
  return r;
}

evblcm::server_status Status() {
  evblcm::server_status s{};
  s.utime = 11;
  s.server_id = "host:1";
  s.start_utime = 10;
  s.stopping = 1;
  for (int k = 0; k < 2; ++k) {
    evblcm::model_info m{};
    m.name = "m" + std::to_string(k);
    m.estimator = "evb";
    m.obs_dim = 11 + k;
    m.act_dim = 3;
    m.tau = 0.5 * k;
    m.power = 2;
    m.loads = k + 1;
    s.models.push_back(m);
  }
  s.num_models = 2;
  ServerCounters c;
  int64_t v = 100;
  for (const ServerCounterField& f : kServerCounterFields) c.*f.value = v++;
  CopyCounters(c, &s);
  s.queue_depth = 4;
  s.in_flight = 5;
  s.max_in_flight = 64;
  s.latency_window = 7;
  s.latency_p50_us = 1.5;
  s.latency_p90_us = 2.5;
  s.latency_p99_us = 3.5;
  s.latency_max_us = 4.5;
  s.mean_batch_rows = 12.25;
  s.auth_key_id = "00112233aabbccdd";
  return s;
}

evblcm::policy_update Update() {
  evblcm::policy_update u{};
  u.learner_id = "learner-1";
  u.iteration = 3;
  u.attempt = 1;
  u.send_utime = 5;
  u.env = "Hopper";
  u.model = "hopper";
  u.num_workers = 4;
  u.total_steps = 1000;
  u.seed = -8;
  u.deterministic = 1;
  u.reward_deadline_ms = 300;
  u.missing = {1, 3};
  u.num_missing = 2;
  u.actor = {0, 255, 7, 128};
  u.actor_len = 4;
  return u;
}

evblcm::rollout_batch Batch() {
  evblcm::rollout_batch b{};
  b.learner_id = "l";
  b.iteration = 2;
  b.worker_id = 1;
  b.worker_instance = "w-1";
  b.status = evblcm::rollout_batch::STATUS_OK;
  b.error = "";
  b.steps = 2;
  b.obs_dim = 1;
  b.act_dim = 1;
  b.obs = {1, 2};
  b.act = {3, 4};
  b.env_act = {0.3, 0.4};
  b.true_reward = {5, 6};
  b.reward = {7, 8};
  b.flags = {1 | (2 << 2), 2 | (1 << 2)};
  b.final_steps = {1};
  b.final_obs = {9};
  b.episode_returns = {10.5};
  b.episode_lengths = {17};
  b.obs_len = b.act_len = b.env_act_len = b.true_reward_len = b.reward_len = b.flags_len = 2;
  b.num_final = 1;
  b.final_obs_len = 1;
  b.num_episodes = 1;
  b.worker_utime = 12;
  b.collect_us = 13;
  b.score_us = 14;
  b.env_steps_per_second = 15.5;
  b.reward_requests = 16;
  b.client_sent = 17;
  b.client_resent = 18;
  b.client_deadline_exceeded = 19;
  b.client_stale_replies = 20;
  return b;
}

TEST(MessageLayoutsTest, EveryLayoutEncodesAsLcmGenDoes) {
  EXPECT_EQ(LcmLayoutEncode(Request("client-7")), Encode(Request("client-7")));
  EXPECT_EQ(LcmLayoutEncode(Reply()), Encode(Reply()));
  EXPECT_EQ(LcmLayoutEncode(Status()), Encode(Status()));
  EXPECT_EQ(LcmLayoutEncode(Update()), Encode(Update()));
  EXPECT_EQ(LcmLayoutEncode(Batch()), Encode(Batch()));
}

TEST(MessageLayoutsTest, EveryLayoutWalksExactlyTheEncodingAndNoLess) {
  const auto check = [](const std::vector<uint8_t>& bytes, auto scratch) {
    LcmLayoutWalker whole(bytes.data(), static_cast<int64_t>(bytes.size()));
    ASSERT_TRUE(whole.Skip(8) && LcmWalk(whole, scratch));
    EXPECT_EQ(whole.position(), static_cast<int64_t>(bytes.size()));
    // every shorter prefix runs out somewhere
    for (size_t n = 8; n < bytes.size(); ++n) {
      LcmLayoutWalker cut(bytes.data(), static_cast<int64_t>(n));
      EXPECT_FALSE(cut.Skip(8) && LcmWalk(cut, scratch)) << n;
    }
  };
  check(Encode(Request("c")), evblcm::reward_request{});
  check(Encode(Reply()), evblcm::reward_reply{});
  check(Encode(Status()), evblcm::server_status{});
  check(Encode(Update()), evblcm::policy_update{});
  check(Encode(Batch()), evblcm::rollout_batch{});
}

TEST(MessageLayoutsTest, FieldOffsetsFollowTheVariableLengthFieldsBeforeThem) {
  // send_utime follows the request id and the client id, whose length varies
  for (const std::string id : {"a", "client-0123456789"}) {
    evblcm::reward_request r = Request(id);
    std::vector<uint8_t> bytes = Encode(r);
    const auto at = LcmFieldOffset<&evblcm::reward_request::send_utime>(bytes.data(), bytes.size());
    ASSERT_TRUE(at.has_value());
    EXPECT_EQ(*at, 8u + 8u + 4u + id.size() + 1u) << id;
    ASSERT_TRUE(LcmPatchScalar<&evblcm::reward_request::send_utime>(&bytes, 0x1122334455667788));
    r.send_utime = 0x1122334455667788;
    EXPECT_EQ(bytes, Encode(r)) << "the patch changed other bytes";
  }
  // the first field, and one behind an array of nested structs
  const auto status = Encode(Status());
  EXPECT_EQ(LcmFieldOffset<&evblcm::server_status::utime>(status.data(), status.size()), 8u);
  std::vector<uint8_t> patched = status;
  ASSERT_TRUE(LcmPatchScalar<&evblcm::server_status::auth_rejected>(&patched, -5));
  evblcm::server_status s = Status();
  s.auth_rejected = -5;
  EXPECT_EQ(patched, Encode(s));
  // too short to reach the field
  std::vector<uint8_t> cut(status.begin(), status.begin() + 20);
  EXPECT_FALSE(LcmPatchScalar<&evblcm::server_status::auth_rejected>(&cut, 1));
}

TEST(ServerCountersTest, TheTableCoversTheStatusCountersOnceEach) {
  std::set<std::string> names;
  for (const ServerCounterField& f : kServerCounterFields) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    EXPECT_GT(std::string(f.description).size(), 5u) << f.name;
  }
  // a status message carries every counter: set through the table, through the wire and back
  const evblcm::server_status s = Status();
  std::string error;
  const auto back = DecodeStatus(Encode(s).data(), s.getEncodedSize(), &error);
  ASSERT_TRUE(back) << error;
  const ServerCounters c = CountersOf(*back);
  int64_t v = 100;
  for (const ServerCounterField& f : kServerCounterFields) EXPECT_EQ(c.*f.value, v++) << f.name;
  EXPECT_EQ(back->requests, 100);
  EXPECT_EQ(back->auth_rejected, 100 + static_cast<int64_t>(std::size(kServerCounterFields)) - 1);
  // the stop line: every counter, in table order
  const std::string line = FormatCounters(c);
  EXPECT_EQ(line.rfind("requests=100 replies_ok=101 rows=102 ", 0), 0u) << line;
  EXPECT_NE(line.find(" auth_rejected=" + std::to_string(back->auth_rejected)), std::string::npos) << line;
  EXPECT_EQ(c.errors(), c.decode_errors + c.client_id_errors + c.bad_request + c.unknown_model + c.too_large +
                            c.internal_errors + c.auth_rejected);
}

}  // namespace
}  // namespace evb::protocol
