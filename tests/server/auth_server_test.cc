// A server and clients with a shared key, over memq: sealed requests are answered with sealed
// replies equal to the offline scores; unsealed, forged, other-key and replayed requests get no
// reply and are counted; a client keeps only the reply sealed with its key (not one in the clear,
// with another key, forged or replayed).
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "client/reward_client.h"
#include "server/request_handler.h"
#include "server/reward_server.h"
#include "tests/support/expert_data.h"
#include "tests/support/requests.h"
#include "tests/support/scratch_dir.h"

namespace evb::server {
namespace {

using namespace std::chrono_literals;

class AuthServerTest : public ::testing::Test {
 protected:
  testing_support::ScratchDir scratch_{"auth_server_test_"};
  void SetUp() override {
    const testing_support::ExpertRows e = testing_support::LoadExpert("Hopper", 1000);
    obs_ = e.obs;
    act_ = e.act;
    const std::string path = scratch_.File("hopper.model");
    testing_support::SaveSmallEvbModel(e, path);
    models_.Load("hopper", path);
  }
  std::unique_ptr<RewardServer> StartServer(std::shared_ptr<const protocol::AuthKey> key) {
    ServerConfig config;
    config.status_period_ms = 0;
    config.auth_key = std::move(key);
    auto s = std::make_unique<RewardServer>(*request_lcm_, *reply_lcm_, models_, config);
    s->Start();
    return s;
  }
  std::unique_ptr<client::RewardClient> MakeClient(std::shared_ptr<const protocol::AuthKey> key,
                                                   std::chrono::milliseconds deadline = 10s,
                                                   std::chrono::milliseconds retry = 50ms) {
    client::ClientConfig c;
    c.deadline = deadline;
    c.retry_interval = retry;
    c.max_retry_interval = std::max(retry, c.max_retry_interval);
    c.auth_key = std::move(key);
    return std::make_unique<client::RewardClient>(request_lcm_, reply_lcm_, c);
  }
  // publishes raw bytes on the request channel and waits until the server counted them
  void PublishRaw(const RewardServer& s, const std::vector<uint8_t>& bytes) {
    const int64_t before = s.counters().requests;
    request_lcm_->publish("EVB_REWARD_REQUEST", bytes.data(), static_cast<unsigned int>(bytes.size()));
    for (int i = 0; i < 500 && s.counters().requests == before; ++i) std::this_thread::sleep_for(2ms);
  }
  static std::vector<uint8_t> Encode(const evblcm::reward_request& r) {
    std::vector<uint8_t> bytes(static_cast<size_t>(r.getEncodedSize()));
    r.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    return bytes;
  }

  std::shared_ptr<const protocol::AuthKey> key_a_ =
      std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromBytes(std::string(32, 'k')));
  std::shared_ptr<const protocol::AuthKey> key_b_ =
      std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromBytes(std::string(40, 'z')));
  RowMatrix obs_, act_;
  ModelStore models_;
  std::shared_ptr<lcm::LCM> request_lcm_ = std::make_shared<lcm::LCM>("memq://");
  std::shared_ptr<lcm::LCM> reply_lcm_ = std::make_shared<lcm::LCM>("memq://");
};

TEST_F(AuthServerTest, SealedRequestsAreAnsweredExactlyAndTheRestAreRefusedAndCounted) {
  auto server = StartServer(key_a_);
  auto client = MakeClient(key_a_);
  const auto r = client->Score("hopper", obs_.topRows(300), act_.topRows(300));
  ASSERT_TRUE(r.ok()) << r.error;
  Vector omega, reward;
  models_.Find("hopper")->Score(ConcatRows(obs_.topRows(300), act_.topRows(300)), &omega, &reward);
  EXPECT_EQ(r.omega, omega);
  EXPECT_EQ(r.reward, reward);

  // unsealed, sealed with another key, forged, replayed: no reply, each counted
  const auto plain = Encode(testing_support::MakeRequest(obs_, act_, 900, "intruder", "hopper", 0, 10));
  PublishRaw(*server, plain);
  PublishRaw(*server, protocol::Seal(*key_b_, plain.data(), plain.size(), protocol::AuthNowMicros(), 1));
  auto forged = protocol::Seal(*key_a_, plain.data(), plain.size(), protocol::AuthNowMicros(), 2);
  forged[protocol::kAuthHeaderBytes + 20] ^= 0x40;
  PublishRaw(*server, forged);
  const auto sealed = protocol::Seal(*key_a_, plain.data(), plain.size(), protocol::AuthNowMicros(), 3);
  PublishRaw(*server, sealed);
  PublishRaw(*server, sealed);  // a replay of an accepted one
  std::this_thread::sleep_for(100ms);
  const ServerCounters c = server->counters();
  EXPECT_EQ(c.auth_rejected, 4);
  // the client's request (each of its sends may be answered: a resend after the reply went out is
  // scored again, as a slow sanitizer build shows) and the one accepted copy
  EXPECT_GE(c.replies_ok, 2);
  EXPECT_LE(c.replies_ok, 1 + r.attempts);
  EXPECT_EQ(server->Status().auth_key_id, key_a_->IdHex());

  // a client without the key gets nothing back (the keyed client gone first: two clients' threads
  // handling one memq LCM race for its notifications, and the loser blocks in LCM's read)
  client.reset();
  auto outsider = MakeClient(nullptr, 500ms);
  const auto refused = outsider->Score("hopper", obs_.topRows(10), act_.topRows(10));
  EXPECT_EQ(refused.status, client::ScoreStatus::kDeadlineExceeded);
  EXPECT_GE(server->counters().auth_rejected, 5);
  server->Stop();
}

TEST_F(AuthServerTest, AServerWithoutAKeyRefusesSealedRequestsAsSuch) {
  auto server = StartServer(nullptr);
  auto keyed = MakeClient(key_a_, 300ms);
  const auto r = keyed->Score("hopper", obs_.topRows(10), act_.topRows(10));
  EXPECT_EQ(r.status, client::ScoreStatus::kDeadlineExceeded);
  const ServerCounters c = server->counters();
  EXPECT_GE(c.auth_rejected, 1);  // named as a key problem,
  EXPECT_EQ(c.decode_errors, 0);  // not as bytes it cannot read
  EXPECT_EQ(c.replies_ok, 0);
  // gone before the next client starts: two clients' threads handling one memq LCM race for its
  // notifications, and the loser blocks in LCM's read for good
  keyed.reset();
  // a client without a key is served as before
  auto plain = MakeClient(nullptr);
  EXPECT_TRUE(plain->Score("hopper", obs_.topRows(10), act_.topRows(10)).ok());
  server->Stop();
}

// a scripted server: opens each sealed request, and answers it first in the clear, then sealed with
// another key, then forged, and last properly sealed (twice: the copy is a replay)
class ScriptedServer {
 public:
  ScriptedServer(std::shared_ptr<lcm::LCM> requests, std::shared_ptr<lcm::LCM> replies,
                 const RewardModel& model, const protocol::AuthKey& key, const protocol::AuthKey& other)
      : requests_(std::move(requests)),
        replies_(std::move(replies)),
        model_(model),
        key_(key),
        other_(other),
        verifier_(key, std::chrono::milliseconds(10000)) {
    requests_->subscribe("EVB_REWARD_REQUEST", &ScriptedServer::Handle, this);
    pump_ = std::thread([this] {
      while (running_) requests_->handleTimeout(5);
    });
  }
  ~ScriptedServer() {
    running_ = false;
    pump_.join();
  }
  std::atomic<int> answered{0};

 private:
  void Handle(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    const uint8_t* message = nullptr;
    size_t size = 0;
    if (verifier_.Open(static_cast<const uint8_t*>(rbuf->data), rbuf->data_size, protocol::AuthNowMicros(),
                       &message, &size) != protocol::AuthError::kNone)
      return;
    evblcm::reward_request request;
    ASSERT_GT(request.decode(message, 0, static_cast<int>(size)), 0);
    evblcm::reward_reply reply = ScoreRequest(request, model_);
    std::vector<uint8_t> bytes(static_cast<size_t>(reply.getEncodedSize()));
    reply.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    const std::string channel = "EVB_REWARD_REPLY_" + request.client_id;
    auto publish = [&](const std::vector<uint8_t>& b) {
      replies_->publish(channel, b.data(), static_cast<unsigned int>(b.size()));
    };
    const int64_t now = protocol::AuthNowMicros();
    publish(bytes);                                                       // in the clear
    publish(protocol::Seal(other_, bytes.data(), bytes.size(), now, 1));  // another key
    auto forged = protocol::Seal(key_, bytes.data(), bytes.size(), now, 2);
    forged[forged.size() - 40] ^= 1;  // a score changed in flight
    publish(forged);
    const auto good = protocol::Seal(key_, bytes.data(), bytes.size(), now, 3);
    publish(good);
    publish(good);  // replayed
    ++answered;
  }
  std::shared_ptr<lcm::LCM> requests_, replies_;
  const RewardModel& model_;
  const protocol::AuthKey& key_;
  const protocol::AuthKey& other_;
  protocol::AuthVerifier verifier_;
  std::atomic<bool> running_{true};
  std::thread pump_;
};

TEST_F(AuthServerTest, AClientKeepsOnlyTheReplySealedWithItsKey) {
  const auto model = models_.Find("hopper");
  ScriptedServer scripted(request_lcm_, reply_lcm_, *model, *key_a_, *key_b_);
  auto client = MakeClient(key_a_, 10s, 3s);  // no resend however loaded the machine
  const auto r = client->Score("hopper", obs_.topRows(50), act_.topRows(50));
  ASSERT_TRUE(r.ok()) << r.error;
  Vector omega, reward;
  model->Score(ConcatRows(obs_.topRows(50), act_.topRows(50)), &omega, &reward);
  EXPECT_EQ(r.omega, omega);
  EXPECT_EQ(r.reward, reward);
  // the clear, other-key and forged copies came before the good one, the replay after it
  std::this_thread::sleep_for(50ms);
  const client::ClientStats st = client->stats();
  EXPECT_EQ(scripted.answered.load(), 1);
  EXPECT_EQ(st.auth_rejected, 4) << "clear, other key, forged, replayed";
  EXPECT_EQ(st.malformed_replies, 0);
}

}  // namespace
}  // namespace evb::server
