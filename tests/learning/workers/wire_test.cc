// The rollout wire format: RolloutBatch <-> rollout_batch round trip, the layout-walking decoders
// (every truncation, trailing bytes, lying length fields refused), the validation of batches,
// and the endpoint helpers (port offsets, step shares, seeds).
#include "learning/workers/wire.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/base/check.h"
#include "protocol/channel.h"
#include "protocol/decoders.h"
#include "protocol/endpoints.h"
#include "learning/rl/rollout.h"
#include "learning/workers/rollout_endpoints.h"

namespace evb::workers {
namespace {

using protocol::DecodePolicyUpdate;
using protocol::DecodeRolloutBatch;
using protocol::Encode;

// a hand-made batch of 5 steps: an episode terminates at step 1, one is truncated at 3, the
// batch cuts the last one at 4
rl::RolloutBatch SampleBatch() {
  rl::RolloutBatch b;
  const int n = 5;
  b.obs = RowMatrix::Zero(n, 3);
  b.act = RowMatrix::Zero(n, 2);
  for (int t = 0; t < n; ++t) {
    for (int j = 0; j < 3; ++j) b.obs(t, j) = 0.1 * t + j + 1e-17 * (t + 1);
    for (int j = 0; j < 2; ++j) b.act(t, j) = -1.5 + 0.7 * t - j;
  }
  b.env_act = b.act.cwiseMax(-1.0).cwiseMin(1.0);
  b.true_reward = Vector::LinSpaced(n, 1.0, 2.0);
  b.reward = Vector::LinSpaced(n, 0.25, 0.75);
  b.terminated = {0, 1, 0, 0, 0};
  b.truncated = {0, 0, 0, 1, 0};
  b.ends = {rl::StepEnd::kNone, rl::StepEnd::kTerminated, rl::StepEnd::kNone, rl::StepEnd::kTruncated,
            rl::StepEnd::kTruncated};
  b.final_steps = {3, 4};
  b.final_obs = RowMatrix::Constant(2, 3, 0.5);
  b.episode_returns = {3.5, 1000.25};
  b.episode_lengths = {2, 1000};
  return b;
}

evblcm::rollout_batch SampleMessage() {
  evblcm::rollout_batch m{};
  m.learner_id = "learner-1";
  m.iteration = 4;
  m.worker_id = 1;
  m.worker_instance = "worker-9";
  m.status = evblcm::rollout_batch::STATUS_OK;
  BatchToWire(SampleBatch(), &m);
  return m;
}

void ExpectSameBatch(const rl::RolloutBatch& a, const rl::RolloutBatch& b) {
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.act, b.act);
  EXPECT_EQ(a.env_act, b.env_act);
  EXPECT_EQ(a.true_reward, b.true_reward);
  EXPECT_EQ(a.reward, b.reward);
  EXPECT_EQ(a.terminated, b.terminated);
  EXPECT_EQ(a.truncated, b.truncated);
  EXPECT_EQ(a.ends, b.ends);
  EXPECT_EQ(a.final_steps, b.final_steps);
  EXPECT_EQ(a.final_obs, b.final_obs);
  EXPECT_EQ(a.episode_returns, b.episode_returns);
  EXPECT_EQ(a.episode_lengths, b.episode_lengths);
}

TEST(RolloutWireTest, BatchRoundTripsBitForBit) {
  const std::vector<uint8_t> bytes = Encode(SampleMessage());
  std::string error;
  const auto decoded = DecodeRolloutBatch(bytes.data(), static_cast<int64_t>(bytes.size()), &error);
  ASSERT_TRUE(decoded) << error;
  EXPECT_EQ(decoded->learner_id, "learner-1");
  EXPECT_EQ(decoded->worker_instance, "worker-9");
  const auto batch = BatchFromWire(*decoded, 5, 3, 2, &error);
  ASSERT_TRUE(batch) << error;
  ExpectSameBatch(*batch, SampleBatch());
}

TEST(RolloutWireTest, EveryTruncationAndTrailingBytesAreRefused) {
  evblcm::policy_update u{};
  u.learner_id = "l";
  u.env = "Hopper";
  u.model = "m";
  u.missing = {1, 2};
  u.num_missing = 2;
  u.actor = {1, 2, 3, 4, 5};
  u.actor_len = 5;
  const std::vector<uint8_t> update = Encode(u);
  const std::vector<uint8_t> batch = Encode(SampleMessage());
  std::string error;
  ASSERT_TRUE(DecodePolicyUpdate(update.data(), static_cast<int64_t>(update.size()), &error)) << error;
  for (size_t n = 0; n < update.size(); ++n)
    EXPECT_FALSE(DecodePolicyUpdate(update.data(), static_cast<int64_t>(n), &error)) << n;
  for (size_t n = 0; n < batch.size(); ++n)
    EXPECT_FALSE(DecodeRolloutBatch(batch.data(), static_cast<int64_t>(n), &error)) << n;
  std::vector<uint8_t> longer = batch;
  longer.push_back(0);
  EXPECT_FALSE(DecodeRolloutBatch(longer.data(), static_cast<int64_t>(longer.size()), &error));
  EXPECT_NE(error.find("1 trailing bytes"), std::string::npos) << error;
  // one type is not the other
  EXPECT_FALSE(DecodeRolloutBatch(update.data(), static_cast<int64_t>(update.size()), &error));
  EXPECT_NE(error.find("not a rollout_batch"), std::string::npos) << error;
}

TEST(RolloutWireTest, LyingLengthFieldsAreRefusedBeforeAllocating) {
  evblcm::policy_update u{};
  u.learner_id = "l";
  u.env = "Hopper";
  u.model = "m";
  u.actor = {1, 2, 3};
  u.actor_len = 3;
  for (const uint32_t len : {0x7fffffffu, 0x80000000u, 4u}) {
    std::vector<uint8_t> bytes = Encode(u);
    const size_t at = bytes.size() - 3 - 4;  // actor_len sits just before the actor bytes
    for (int k = 0; k < 4; ++k)
      bytes[at + static_cast<size_t>(k)] = static_cast<uint8_t>(len >> (24 - 8 * k));
    std::string error;
    EXPECT_FALSE(DecodePolicyUpdate(bytes.data(), static_cast<int64_t>(bytes.size()), &error)) << len;
    EXPECT_NE(error.find("length field"), std::string::npos) << error;
  }
}

TEST(RolloutWireTest, ValidationNamesTheProblem) {
  const auto refused = [](evblcm::rollout_batch m, int steps = 5) {
    std::string error;
    EXPECT_FALSE(BatchFromWire(m, steps, 3, 2, &error));
    return error;
  };
  EXPECT_NE(refused(SampleMessage(), 6).find("expected 6 steps"), std::string::npos);
  auto m = SampleMessage();
  m.obs_len -= 1;
  EXPECT_NE(refused(m).find("size field"), std::string::npos);
  m = SampleMessage();
  m.reward[2] = std::nan("");
  EXPECT_NE(refused(m).find("non-finite"), std::string::npos);
  m = SampleMessage();
  m.flags[4] = 0;  // the last step must end a segment
  EXPECT_NE(refused(m).find("step 4"), std::string::npos);
  m = SampleMessage();
  m.flags[1] = 1 | (2 << 2);  // terminated but marked for bootstrap
  EXPECT_NE(refused(m).find("step 1"), std::string::npos);
  m = SampleMessage();
  m.final_steps[0] = 2;
  EXPECT_NE(refused(m).find("truncated step 3"), std::string::npos);
  m = SampleMessage();
  m.episode_lengths[0] = 0;
  EXPECT_NE(refused(m).find("episode length"), std::string::npos);
}

TEST(RolloutEndpointsTest, RolloutTrafficHasItsOwnPorts) {
  const RolloutUrls u = RolloutUrlsFor("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(u.policy_url, "udpm://239.255.76.67:7669?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(u.batch_url, "udpm://239.255.76.67:7670?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(protocol::ReplyUrlFor("udpm://239.255.76.67:7667"), "udpm://239.255.76.67:7668");
  EXPECT_EQ(RolloutUrlsFor("memq://").policy_url, "memq://");
  EXPECT_THROW(RolloutUrlsFor("udpm://239.255.76.67:65533"), InputError);
  EXPECT_NO_THROW(RolloutUrlsFor("udpm://239.255.76.67:65532"));
  EXPECT_THROW(protocol::ReplyUrlFor("udpm://239.255.76.67:65535"), InputError);
}

TEST(RolloutEndpointsTest, StepSharesAddUpAndSeedsDiffer) {
  for (int n = 1; n <= 7; ++n) {
    int sum = 0;
    for (int k = 0; k < n; ++k) sum += StepsForWorker(1024, n, k);
    EXPECT_EQ(sum, 1024) << n;
  }
  EXPECT_EQ(StepsForWorker(1024, 3, 0), 342);
  EXPECT_EQ(StepsForWorker(1024, 3, 2), 341);
  EXPECT_THROW(StepsForWorker(2, 3, 0), InputError);
  EXPECT_THROW(StepsForWorker(10, 3, 3), InputError);
  std::set<uint64_t> seeds;
  for (int k = 0; k < 4; ++k)
    for (int64_t it = 1; it <= 4; ++it) seeds.insert(IterationSeed(1, k, it, 0));
  seeds.insert(IterationSeed(2, 0, 1, 0));
  seeds.insert(IterationSeed(1, 0, 1, 1));
  EXPECT_EQ(seeds.size(), 18u);
  EXPECT_EQ(IterationSeed(1, 2, 3, 0), IterationSeed(1, 2, 3, 0));
}

}  // namespace
}  // namespace evb::workers
