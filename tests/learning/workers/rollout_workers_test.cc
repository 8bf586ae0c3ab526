// The learner's RolloutPool and RolloutWorkers in process over memq://, with a real RewardServer
// (also over memq) behind each worker's RewardClient. One thread pumps the shared bus and runs the
// workers' pending work (the pool's pump function), so every exchange is deterministic: policy
// updates and batches, a lost batch re-requested, stale / foreign / duplicate / invalid batches
// discarded, malformed messages survived on both sides, and reward or update failures surfacing
// as RolloutError instead of batches.
#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <sstream>

#include "core/base/check.h"
#include "core/model.h"
#include "learning/rl/agent.h"
#include "server/model_store.h"
#include "server/reward_server.h"
#include "learning/sim/locomotion.h"
#include "tests/support/expert_data.h"
#include "tests/support/scratch_dir.h"
#include "learning/learner/rollout_pool.h"
#include "learning/workers/rollout_worker.h"
#include "learning/workers/wire.h"
#include "protocol/channel.h"
#include "protocol/decoders.h"

namespace evb::workers {
namespace {

using protocol::DecodeRolloutBatch;
using protocol::Encode;

using namespace evb::learner;  // the pool (the test is the learner)

using namespace std::chrono_literals;
using Batch = evblcm::rollout_batch;

// a reward_server over two memq instances (requests, replies), each pumped by one thread
class InProcessRewardServer {
 public:
  explicit InProcessRewardServer(const server::ModelStore& models) {
    server::ServerConfig config;
    config.status_period_ms = 0;
    server_ = std::make_unique<server::RewardServer>(*request_lcm, *reply_lcm, models, config);
    server_->Start();
  }
  ~InProcessRewardServer() { server_->Stop(); }
  std::unique_ptr<client::RewardClient> MakeClient(std::chrono::milliseconds deadline = 10s) {
    client::ClientConfig c;
    c.deadline = deadline;
    return std::make_unique<client::RewardClient>(request_lcm, reply_lcm, c);
  }
  std::shared_ptr<lcm::LCM> request_lcm = std::make_shared<lcm::LCM>("memq://");
  std::shared_ptr<lcm::LCM> reply_lcm = std::make_shared<lcm::LCM>("memq://");

 private:
  std::unique_ptr<server::RewardServer> server_;
};

// forwards what workers publish on their own memq instance to the pool's bus, through a filter
// that may drop, alter or multiply each message
class Forwarder {
 public:
  using Filter = std::function<std::vector<std::vector<uint8_t>>(const std::vector<uint8_t>&)>;
  Forwarder(std::shared_ptr<lcm::LCM> from, std::shared_ptr<lcm::LCM> to, Filter filter)
      : from_(std::move(from)), to_(std::move(to)), filter_(std::move(filter)) {
    from_->subscribe(kDefaultBatchChannel, &Forwarder::Handle, this);
  }
  void Drain() {
    while (from_->handleTimeout(0) > 0) {
    }
  }
  void Handle(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    const auto* p = static_cast<const uint8_t*>(buffer->data);
    for (const auto& bytes : filter_(std::vector<uint8_t>(p, p + buffer->data_size)))
      to_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }

 private:
  std::shared_ptr<lcm::LCM> from_, to_;
  Filter filter_;
};

// a policy update for iteration 1 of a Hopper learner, 100 steps, without an actor
evblcm::policy_update HandMadeUpdate(const std::string& learner_id, int num_workers) {
  evblcm::policy_update u{};
  u.learner_id = learner_id;
  u.iteration = 1;
  u.env = "Hopper";
  u.model = "hopper";
  u.num_workers = num_workers;
  u.total_steps = 100;
  u.reward_deadline_ms = 1000;
  return u;
}

class RolloutWorkersTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto e = testing_support::LoadExpert("Hopper", 1000);
    scratch_ = std::make_unique<testing_support::ScratchDir>("evb_workers_");
    model_path_ = scratch_->File("hopper.model");
    testing_support::SaveSmallEvbModel({e.obs, e.act}, model_path_);
  }

  void SetUp() override {
    models_.Load("hopper", model_path_);
    server_ = std::make_unique<InProcessRewardServer>(models_);
    client_ = server_->MakeClient();
    auto env = sim::MakeEnvironment("Hopper");
    agent_ = rl::Agent::Make(env->obs_dim(), env->act_dim(), rl::PolicyOptions{}, rl::ValueOptions{}, 7);
  }

  PoolConfig Config(int workers, int steps) const {
    PoolConfig c;
    c.learner_id = "learner-test";
    c.env = "Hopper";
    c.model = "hopper";
    c.num_workers = workers;
    c.total_steps = steps;
    c.seed = 11;
    c.rerequest_interval = 30ms;
    c.deadline = 20s;
    return c;
  }

  std::unique_ptr<RolloutWorker> MakeWorker(int id, std::shared_ptr<lcm::LCM> policy,
                                            std::shared_ptr<lcm::LCM> batch,
                                            client::RewardClient* client = nullptr,
                                            std::shared_ptr<const protocol::AuthKey> key = nullptr) {
    WorkerConfig c;
    c.worker_id = id;
    c.auth_key = std::move(key);
    c.env = "Hopper";
    c.model = "hopper";
    c.reward_chunk_rows = 64;  // several requests per batch
    return std::make_unique<RolloutWorker>(std::move(policy), std::move(batch), client ? *client : *client_,
                                           c, &log_);
  }

  // the pool's pump: the bus, the workers' pending work, whatever the forwarder holds, and the
  // bus again (so the pool sees every batch a pump produced before it decides to re-request)
  static RolloutPool::Pump PumpOf(const std::shared_ptr<lcm::LCM>& bus,
                                  const std::vector<RolloutWorker*>& workers,
                                  Forwarder* forwarder = nullptr) {
    return [=](std::chrono::milliseconds wait) {
      if (bus->handleTimeout(static_cast<int>(wait.count())) > 0)
        while (bus->handleTimeout(0) > 0) {
        }
      for (RolloutWorker* w : workers) w->RunPending();
      if (forwarder) forwarder->Drain();
      while (bus->handleTimeout(0) > 0) {
      }
    };
  }

  // one clean collection of iteration 1 (2 workers, 300 steps), for comparison
  rl::RolloutBatch CleanBatch() {
    auto bus = std::make_shared<lcm::LCM>("memq://");
    auto w0 = MakeWorker(0, bus, bus), w1 = MakeWorker(1, bus, bus);
    RolloutPool pool(bus, bus, Config(2, 300));
    pool.set_pump(PumpOf(bus, {w0.get(), w1.get()}));
    return pool.Collect(agent_, 1).batch;
  }

  static void ExpectSameRows(const rl::RolloutBatch& a, const rl::RolloutBatch& b) {
    EXPECT_EQ(a.obs, b.obs);
    EXPECT_EQ(a.act, b.act);
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(a.true_reward, b.true_reward);
    EXPECT_EQ(a.ends, b.ends);
  }

  static void TearDownTestSuite() { scratch_.reset(); }
  static inline std::unique_ptr<testing_support::ScratchDir> scratch_;
  static inline std::string model_path_;
  server::ModelStore models_;
  std::unique_ptr<InProcessRewardServer> server_;
  std::unique_ptr<client::RewardClient> client_;
  rl::Agent agent_;
  std::ostringstream log_;
};

TEST_F(RolloutWorkersTest, PoolAndWorkersExchangePoliciesAndBatchesWithServerRewards) {
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto w0 = MakeWorker(0, bus, bus), w1 = MakeWorker(1, bus, bus);
  RolloutPool pool(bus, bus, Config(2, 301));
  pool.set_pump(PumpOf(bus, {w0.get(), w1.get()}));
  const auto model = models_.Find("hopper");
  for (int64_t it = 1; it <= 2; ++it) {
    const Collection c = pool.Collect(agent_, it);
    // 151 + 150 steps in worker order, each part ending a segment
    ASSERT_EQ(c.batch.steps(), 301);
    ASSERT_EQ(c.reports.size(), 2u);
    EXPECT_EQ(c.reports[0].steps, 151);
    EXPECT_EQ(c.reports[1].steps, 150);
    EXPECT_EQ(c.reports[0].reward_requests, 3);
    EXPECT_NE(c.batch.ends[150], rl::StepEnd::kNone);
    EXPECT_NE(c.batch.ends[300], rl::StepEnd::kNone);
    // the learned reward is the model's on (s_t, executed a_t), bit for bit, and not the true one
    Vector omega, reward;
    model->Score(ConcatRows(c.batch.obs, c.batch.env_act), &omega, &reward);
    EXPECT_EQ(c.batch.reward, reward);
    EXPECT_NE(c.batch.reward, c.batch.true_reward);
    EXPECT_EQ(c.rerequests, 0);
  }
  EXPECT_EQ(w0->counters().batches, 2);
  EXPECT_EQ(w1->counters().batches, 2);
  EXPECT_EQ(pool.counters().accepted, 4);
  EXPECT_EQ(pool.counters().published, 2);
  // the same run again gives the same batch: seeds come from (seed, worker, iteration)
  ExpectSameRows(CleanBatch(), CleanBatch());
}

TEST_F(RolloutWorkersTest, ALostBatchIsReRequestedAndArrives) {
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto wire = std::make_shared<lcm::LCM>("memq://");  // worker 1 publishes here
  int seen = 0;
  Forwarder lossy(wire, bus, [&](const std::vector<uint8_t>& bytes) {
    return ++seen == 1 ? std::vector<std::vector<uint8_t>>{} : std::vector<std::vector<uint8_t>>{bytes};
  });
  auto w0 = MakeWorker(0, bus, bus), w1 = MakeWorker(1, bus, wire);
  RolloutPool pool(bus, bus, Config(2, 300));
  pool.set_pump(PumpOf(bus, {w0.get(), w1.get()}, &lossy));
  const Collection c = pool.Collect(agent_, 1);
  EXPECT_GE(c.rerequests, 1);
  EXPECT_GE(pool.counters().republished, 1);
  EXPECT_GE(w1->counters().resends, 1);
  EXPECT_EQ(w1->counters().batches, 1);     // resent from its cache, not collected again
  EXPECT_GE(w0->counters().not_for_me, 1);  // the re-request named only worker 1
  EXPECT_EQ(w0->counters().resends, 0);
  ExpectSameRows(c.batch, CleanBatch());
}

TEST_F(RolloutWorkersTest, StaleForeignDuplicateUnknownAndInvalidBatchesAreDiscarded) {
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto wire = std::make_shared<lcm::LCM>("memq://");
  // worker 0's first batch arrives with altered copies ahead of it and duplicates after it
  int seen = 0;
  Forwarder meddler(wire, bus, [&](const std::vector<uint8_t>& bytes) {
    if (++seen > 1) return std::vector<std::vector<uint8_t>>{bytes};
    std::string error;
    const Batch real = *DecodeRolloutBatch(bytes.data(), static_cast<int64_t>(bytes.size()), &error);
    std::vector<std::vector<uint8_t>> out;
    Batch m = real;
    m.learner_id = "another-learner";
    out.push_back(Encode(m));
    m = real;
    m.iteration = 0;
    out.push_back(Encode(m));
    m = real;
    m.worker_id = 7;
    out.push_back(Encode(m));
    m = real;
    m.reward[5] = std::numeric_limits<double>::infinity();
    out.push_back(Encode(m));
    m = real;
    m.steps += 1;
    out.push_back(Encode(m));
    out.push_back(bytes);
    out.push_back(bytes);
    m = real;
    m.worker_instance = "an-impostor";
    out.push_back(Encode(m));
    return out;
  });
  auto w0 = MakeWorker(0, bus, wire), w1 = MakeWorker(1, bus, bus);
  RolloutPool pool(bus, bus, Config(2, 300), &log_);
  pool.set_pump(PumpOf(bus, {w0.get(), w1.get()}, &meddler));
  const Collection c = pool.Collect(agent_, 1);
  ExpectSameRows(c.batch, CleanBatch());
  const PoolCounters k = pool.counters();
  EXPECT_EQ(k.foreign, 1);
  EXPECT_EQ(k.stale, 1);
  EXPECT_EQ(k.unknown_worker, 1);
  EXPECT_EQ(k.invalid, 2);
  EXPECT_EQ(k.duplicates, 2);
  EXPECT_EQ(k.shared_ids, 1);
  EXPECT_EQ(k.accepted, 2);
  EXPECT_NE(log_.str().find("both use this worker id"), std::string::npos) << log_.str();
  // the next iteration goes through as usual
  const Collection c2 = pool.Collect(agent_, 2);
  EXPECT_EQ(c2.batch.steps(), 300);
}

TEST_F(RolloutWorkersTest, MalformedMessagesDoNotCrashEitherSide) {
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto w0 = MakeWorker(0, bus, bus);
  RolloutPool pool(bus, bus, Config(1, 100), &log_);
  pool.set_pump(PumpOf(bus, {w0.get()}));
  // junk on both channels: bytes, nothing, the other type, a truncated update, a lying length
  const char junk[] = "not an lcm message";
  evblcm::policy_update u = HandMadeUpdate("learner-test", 1);
  u.actor = {1, 2, 3};
  u.actor_len = 3;
  std::vector<uint8_t> truncated = Encode(u);
  truncated.pop_back();
  std::vector<uint8_t> lying = Encode(u);
  lying[lying.size() - 4] = 0x7f;  // actor_len's top byte
  for (const char* channel : {kDefaultPolicyChannel, kDefaultBatchChannel}) {
    bus->publish(channel, junk, sizeof junk);
    bus->publish(channel, junk, 0);
    bus->publish(channel, truncated.data(), static_cast<unsigned>(truncated.size()));
  }
  bus->publish(kDefaultPolicyChannel, lying.data(), static_cast<unsigned>(lying.size()));
  const Batch batch_type{};
  bus->publish(kDefaultPolicyChannel, &batch_type);
  // a decodable update whose actor does not load: answered with STATUS_BAD_UPDATE to its learner
  evblcm::policy_update bad = u;
  bad.learner_id = "mallory";
  bus->publish(kDefaultPolicyChannel, &bad);
  while (bus->handleTimeout(0) > 0) {
  }
  w0->RunPending();
  EXPECT_EQ(w0->counters().decode_errors, 5);
  ASSERT_TRUE(w0->last_batch());
  EXPECT_EQ(w0->last_batch()->status, Batch::STATUS_BAD_UPDATE);
  EXPECT_NE(w0->last_batch()->error.find("the actor does not load"), std::string::npos);
  // both sides still work
  const Collection c = pool.Collect(agent_, 1);
  EXPECT_EQ(c.batch.steps(), 100);
  EXPECT_EQ(pool.counters().decode_errors, 3);
  EXPECT_EQ(pool.counters().foreign, 1);  // mallory's answer
}

TEST_F(RolloutWorkersTest, ARewardFailureSurfacesAsAnErrorNotAsRewards) {
  // a client whose server never answers: nothing pumps its request instance
  auto silent_requests = std::make_shared<lcm::LCM>("memq://");
  auto silent_replies = std::make_shared<lcm::LCM>("memq://");
  client::ClientConfig cc;
  cc.retry_interval = 20ms;
  client::RewardClient unreachable(silent_requests, silent_replies, cc);
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto w0 = MakeWorker(0, bus, bus, &unreachable);
  PoolConfig config = Config(1, 50);
  config.reward_deadline = 200ms;
  RolloutPool pool(bus, bus, config);
  pool.set_pump(PumpOf(bus, {w0.get()}));
  try {
    pool.Collect(agent_, 1);
    FAIL() << "a batch without learned rewards was accepted";
  } catch (const RolloutError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("worker 0: reward_server did not score rows 0-50 with model 'hopper'"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("deadline_exceeded"), std::string::npos) << what;
  }
  EXPECT_EQ(w0->counters().failed, 1);
  EXPECT_EQ(w0->last_batch()->reward_len, 0);
}

TEST_F(RolloutWorkersTest, UpdatesTheWorkerCannotServeAndMissingWorkersAreErrors) {
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto w0 = MakeWorker(0, bus, bus);
  {
    PoolConfig config = Config(1, 50);
    config.model = "walker";
    RolloutPool pool(bus, bus, config);
    pool.set_pump(PumpOf(bus, {w0.get()}));
    try {
      pool.Collect(agent_, 1);
      FAIL();
    } catch (const RolloutError& e) {
      EXPECT_NE(std::string(e.what()).find("expects reward model 'hopper', the learner asked for 'walker'"),
                std::string::npos)
          << e.what();
    }
  }
  // two workers asked for, one running: the deadline names the missing one
  PoolConfig config = Config(2, 50);
  config.learner_id = "learner-2";  // learner-test's iteration 1 is answered (refused) already
  config.deadline = 300ms;
  RolloutPool pool(bus, bus, config);
  pool.set_pump(PumpOf(bus, {w0.get()}));
  try {
    pool.Collect(agent_, 1);
    FAIL();
  } catch (const RolloutError& e) {
    EXPECT_NE(std::string(e.what()).find("no batch from worker 1 for iteration 1"), std::string::npos)
        << e.what();
  }
}

TEST_F(RolloutWorkersTest, WithAKeyOnlySealedRolloutTrafficIsUsed) {
  const auto key = std::make_shared<const protocol::AuthKey>(
      protocol::AuthKey::FromBytes("rollout-key-rollout-key-rollout-key!"));
  const protocol::AuthKey other_key = protocol::AuthKey::FromBytes("another-key-another-key-another-key");
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto wire0 = std::make_shared<lcm::LCM>("memq://"), wire1 = std::make_shared<lcm::LCM>("memq://");
  // worker 0's batch arrives behind an unsealed copy, one sealed with another key, a forged one, and
  // is then replayed; worker 1's first batch is lost, so its batch comes as a resend
  int seen0 = 0, seen1 = 0;
  Forwarder meddler(wire0, bus, [&](const std::vector<uint8_t>& sealed) {
    if (++seen0 > 1) return std::vector<std::vector<uint8_t>>{sealed};
    const uint8_t* inner = nullptr;
    size_t inner_size = 0;
    protocol::AuthVerifier opener(*key, std::chrono::milliseconds(10000));
    EXPECT_EQ(opener.Open(sealed.data(), sealed.size(), protocol::AuthNowMicros(), &inner, &inner_size),
              protocol::AuthError::kNone);
    std::vector<std::vector<uint8_t>> out;
    out.emplace_back(inner, inner + inner_size);
    out.push_back(protocol::Seal(other_key, inner, inner_size, protocol::AuthNowMicros(), 1));
    std::vector<uint8_t> forged = sealed;
    forged[protocol::kAuthHeaderBytes + 40] ^= 1;  // a byte of the batch, HMAC left as it was
    out.push_back(forged);
    out.push_back(sealed);
    out.push_back(sealed);
    return out;
  });
  Forwarder lossy(wire1, bus, [&](const std::vector<uint8_t>& bytes) {
    return ++seen1 == 1 ? std::vector<std::vector<uint8_t>>{} : std::vector<std::vector<uint8_t>>{bytes};
  });
  auto w0 = MakeWorker(0, bus, wire0, nullptr, key), w1 = MakeWorker(1, bus, wire1, nullptr, key);
  // policy updates the workers must not act on: unsealed, and sealed with another key
  const evblcm::policy_update u = HandMadeUpdate("mallory", 2);
  bus->publish(kDefaultPolicyChannel, &u);
  const std::vector<uint8_t> encoded = Encode(u);
  const std::vector<uint8_t> other =
      protocol::Seal(other_key, encoded.data(), encoded.size(), protocol::AuthNowMicros(), 2);
  bus->publish(kDefaultPolicyChannel, other.data(), static_cast<unsigned>(other.size()));
  while (bus->handleTimeout(0) > 0) {
  }
  EXPECT_FALSE(w0->RunPending());
  EXPECT_EQ(w0->counters().auth_rejected, 2);
  EXPECT_EQ(w0->counters().updates, 0);

  PoolConfig config = Config(2, 300);
  config.auth_key = key;
  RolloutPool pool(bus, bus, config, &log_);
  pool.set_pump([&, inner = PumpOf(bus, {w0.get(), w1.get()}, &meddler)](std::chrono::milliseconds wait) {
    inner(wait);
    lossy.Drain();
  });
  const Collection c = pool.Collect(agent_, 1);
  ExpectSameRows(c.batch, CleanBatch());  // sealing changes nothing in the rows
  const PoolCounters k = pool.counters();
  EXPECT_EQ(k.auth_rejected, 4);  // unsealed, other key, forged, replayed
  EXPECT_EQ(k.accepted, 2);
  EXPECT_EQ(k.duplicates, 0);  // the replay never got as far as the duplicate check
  EXPECT_GE(w1->counters().resends, 1);
  EXPECT_EQ(w0->counters().auth_rejected, 2);  // the sealed updates were all taken
  EXPECT_NE(log_.str().find("kind=auth"), std::string::npos) << log_.str();
  // a pool without the key gets nothing: keyed workers refuse its unsealed updates
  auto bus2 = std::make_shared<lcm::LCM>("memq://");
  auto w2 = MakeWorker(0, bus2, bus2, nullptr, key);
  PoolConfig keyless = Config(1, 50);
  keyless.learner_id = "learner-keyless";
  keyless.deadline = 300ms;
  RolloutPool unkeyed(bus2, bus2, keyless);
  unkeyed.set_pump(PumpOf(bus2, {w2.get()}));
  EXPECT_THROW(unkeyed.Collect(agent_, 1), RolloutError);
  EXPECT_GE(w2->counters().auth_rejected, 1);
  EXPECT_EQ(w2->counters().batches, 0);
}

TEST_F(RolloutWorkersTest, ASideWithoutTheKeyNamesTheMissingKey) {
  const auto key = std::make_shared<const protocol::AuthKey>(
      protocol::AuthKey::FromBytes("rollout-key-rollout-key-rollout-key!"));
  // a worker started without the key, a keyed learner: the sealed updates are refused as such
  auto bus = std::make_shared<lcm::LCM>("memq://");
  auto plain_worker = MakeWorker(0, bus, bus);
  PoolConfig keyed = Config(1, 50);
  keyed.auth_key = key;
  keyed.deadline = 300ms;
  RolloutPool pool(bus, bus, keyed);
  pool.set_pump(PumpOf(bus, {plain_worker.get()}));
  EXPECT_THROW(pool.Collect(agent_, 1), RolloutError);
  EXPECT_GE(plain_worker->counters().auth_rejected, 1);
  EXPECT_EQ(plain_worker->counters().decode_errors, 0);  // not "undecodable"
  EXPECT_EQ(plain_worker->counters().batches, 0);
  EXPECT_NE(log_.str().find("detail=sealed_but_no_key"), std::string::npos) << log_.str();

  // a learner started without the key, keyed workers (their batches sealed on the way here)
  auto bus2 = std::make_shared<lcm::LCM>("memq://"), wire = std::make_shared<lcm::LCM>("memq://");
  Forwarder sealer(wire, bus2, [&](const std::vector<uint8_t>& bytes) {
    return std::vector<std::vector<uint8_t>>{
        protocol::Seal(*key, bytes.data(), bytes.size(), protocol::AuthNowMicros(), 9)};
  });
  auto w = MakeWorker(0, bus2, wire);
  PoolConfig plain = Config(1, 50);
  plain.learner_id = "learner-plain";
  plain.deadline = 300ms;
  RolloutPool unkeyed(bus2, bus2, plain);
  unkeyed.set_pump(PumpOf(bus2, {w.get()}, &sealer));
  try {
    unkeyed.Collect(agent_, 1);
    FAIL() << "a sealed batch was used by a learner without the key";
  } catch (const RolloutError& e) {
    EXPECT_NE(std::string(e.what()).find("give the learner their --auth-key-file"), std::string::npos)
        << e.what();
  }
  EXPECT_GE(unkeyed.counters().auth_rejected, 1);
  EXPECT_EQ(unkeyed.counters().decode_errors, 0);
}

}  // namespace
}  // namespace evb::workers
