// The dynamic batcher: which requests are coalesced, in which order, under the row cap; every
// reply carries exactly its own request's rows.
#include "server/batcher.h"

#include <unistd.h>

#include <map>
#include <mutex>

#include <gtest/gtest.h>

#include "core/fit.h"
#include "server/request_handler.h"
#include "tests/support/expert_data.h"
#include "tests/support/requests.h"

namespace evb::server {
namespace {

using Reply = evblcm::reward_reply;

class BatcherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    e_ = testing_support::LoadExpert("Hopper", 1000);
    EstimatorOptions options;
    options.Set("features", "64");
    const RowMatrix rows = ConcatRows(e_.obs, e_.act);
    model_a_ = std::make_shared<const RewardModel>(FitSupportOnly(rows, 11, "evb", options, 1));
    model_b_ = std::make_shared<const RewardModel>(FitSupportOnly(rows, 11, "evb", options, 2));
  }

  Batcher::Item Item(int64_t id, int first, int rows, const std::shared_ptr<const RewardModel>& model) const {
    return {testing_support::MakeRequest(e_.obs, e_.act, id, "c", "m", first, rows), model,
            Batcher::Clock::now()};
  }

  struct Seen {
    Reply reply;
    int batch_rows;
    int order;
  };

  // submits every item before the (single) worker starts, so the batches are deterministic
  std::map<int64_t, Seen> Run(BatchingConfig config, std::vector<Batcher::Item> items) {
    std::mutex mutex;
    std::map<int64_t, Seen> seen;
    int order = 0;
    Batcher dut(config, [&](Reply& reply, const Batcher::Item&, int batch_rows) {
      std::lock_guard<std::mutex> lock(mutex);
      seen[reply.request_id] = Seen{reply, batch_rows, order++};
    });
    for (auto& it : items) dut.Submit(std::move(it));
    EXPECT_EQ(dut.depth(), static_cast<int>(seen.size() + items.size()));
    dut.Start();
    dut.Stop();
    batches_ = dut.batches();
    return seen;
  }

  testing_support::ExpertRows e_;
  std::shared_ptr<const RewardModel> model_a_, model_b_;
  int64_t batches_ = 0;
};

TEST_F(BatcherTest, CoalescesSameModelUpToTheRowCapInArrivalOrder) {
  BatchingConfig config;
  config.max_batch_rows = 100;
  config.workers = 1;
  std::vector<Batcher::Item> items;
  items.push_back(Item(0, 0, 60, model_a_));
  items.push_back(Item(1, 60, 60, model_a_));
  items.push_back(Item(2, 120, 30, model_b_));
  items.push_back(Item(3, 150, 30, model_a_));
  items.push_back(Item(4, 180, 250, model_a_));  // over the cap: scored alone, never split
  items.push_back(Item(5, 430, 10, model_a_));
  const auto seen = Run(config, std::move(items));
  ASSERT_EQ(seen.size(), 6u);
  // batch 1: the front (0) plus same-model requests that fit: 3 (90 rows), 5 (100 rows)
  EXPECT_EQ(seen.at(0).batch_rows, 100);
  EXPECT_EQ(seen.at(3).batch_rows, 100);
  EXPECT_EQ(seen.at(5).batch_rows, 100);
  EXPECT_LT(seen.at(0).order, seen.at(3).order);
  EXPECT_LT(seen.at(3).order, seen.at(5).order);
  // then 1 (the 250 rows of 4 do not fit beside it), 2 (model b), 4 alone
  EXPECT_EQ(seen.at(1).batch_rows, 60);
  EXPECT_EQ(seen.at(2).batch_rows, 30);
  EXPECT_EQ(seen.at(4).batch_rows, 250);
  EXPECT_EQ(batches_, 4);
}

TEST_F(BatcherTest, EveryReplyHoldsExactlyItsOwnRows) {
  BatchingConfig config;
  config.max_batch_rows = 1000;
  config.workers = 1;
  std::vector<Batcher::Item> items;
  const int sizes[] = {1, 17, 240, 3, 100, 0, 239};
  int first = 0;
  for (int k = 0; k < 7; ++k) {
    items.push_back(Item(k, first, sizes[k], k == 3 ? model_b_ : model_a_));
    first += sizes[k];
  }
  const auto seen = Run(config, std::move(items));
  ASSERT_EQ(seen.size(), 7u);
  first = 0;
  for (int k = 0; k < 7; ++k) {
    const Reply& reply = seen.at(k).reply;
    ASSERT_EQ(reply.status, Reply::STATUS_OK) << reply.error;
    ASSERT_EQ(reply.rows, sizes[k]);
    // the same bits as the request scored on its own, whatever it was batched with
    const auto& model = k == 3 ? *model_b_ : *model_a_;
    const Reply alone = ScoreRequest(testing_support::MakeRequest(e_.obs, e_.act, k, "c", "m", first, sizes[k]), model);
    EXPECT_EQ(reply.omega, alone.omega) << "request " << k;
    EXPECT_EQ(reply.reward, alone.reward) << "request " << k;
    first += sizes[k];
  }
  EXPECT_EQ(batches_, 2);  // model a's six requests in one batch, model b's in another
}

TEST_F(BatcherTest, QueueDelayLetsALoneRequestWaitForCompany) {
  BatchingConfig config;
  config.max_batch_rows = 1000;
  config.max_queue_delay_us = 2'000'000;  // long: only the row cap or Stop may end the wait
  config.workers = 1;
  std::mutex mutex;
  std::vector<int> batch_rows;
  Batcher dut(config, [&](Reply&, const Batcher::Item&, int rows) {
    std::lock_guard<std::mutex> lock(mutex);
    batch_rows.push_back(rows);
  });
  dut.Start();
  dut.Submit(Item(0, 0, 600, model_a_));
  dut.Submit(Item(1, 600, 400, model_a_));  // reaches the cap: the batch goes at once
  dut.Submit(Item(2, 0, 5, model_a_));      // waits, then Stop flushes it
  dut.Stop();
  ASSERT_EQ(batch_rows.size(), 3u);
  EXPECT_EQ(batch_rows[0], 1000);
  EXPECT_EQ(batch_rows[1], 1000);
  EXPECT_EQ(batch_rows[2], 5);
}

TEST_F(BatcherTest, RejectsBadConfiguration) {
  const auto sink = [](Reply&, const Batcher::Item&, int) {};
  BatchingConfig c;
  c.max_batch_rows = 0;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c = BatchingConfig{};
  c.max_queue_delay_us = -1;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c = BatchingConfig{};
  c.workers = 0;
  EXPECT_THROW(Batcher(c, sink), InputError);
}

}  // namespace
}  // namespace evb::server
