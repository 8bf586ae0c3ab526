// The batcher on the scheduler: which rows are coalesced and sliced, in which order, under the
// row cap; every reply carries exactly its own request's rows, bit for bit as scored alone, however
// it was sliced; a small client's reply does not wait for a big one's backlog; deadlines and
// preemption are answered with their status.
#include "server/batcher.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include "core/fit.h"
#include "server/request_handler.h"
#include "tests/support/expert_data.h"
#include "tests/support/requests.h"
#include "tests/support/thread_nice.h"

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

  Batcher::Item Item(int64_t id, int first, int rows, const std::shared_ptr<const RewardModel>& model,
                     const std::string& client = "c") const {
    Batcher::Item it;
    it.request = testing_support::MakeRequest(e_.obs, e_.act, id, client, "m", first, rows);
    it.model = model;
    it.received = Batcher::Clock::now();
    return it;
  }

  struct Seen {
    Reply reply;
    int batch_rows;
    int order;
  };

  // every reply the sink gets, by request id, in the order they came (replies come on workers)
  struct Recorder {
    std::mutex mutex;
    std::map<int64_t, Seen> seen;
    int order = 0;
    Batcher::ReplySink Sink() {
      return [this](Reply& reply, const Batcher::Item&, int batch_rows) {
        std::lock_guard<std::mutex> lock(mutex);
        seen[reply.request_id] = Seen{reply, batch_rows, order++};
      };
    }
  };

  // submits every item before the (single) worker starts, so the batches are deterministic (no
  // express lane: its thread would take small requests in an order of its own; its own test)
  std::map<int64_t, Seen> Run(BatchingConfig config, std::vector<Batcher::Item> items) {
    config.express_rows = 0;
    Recorder rec;
    Batcher dut(config, rec.Sink());
    for (auto& it : items) EXPECT_TRUE(dut.Submit(std::move(it)).admitted);
    EXPECT_EQ(dut.depth() + static_cast<int>(rec.seen.size()), static_cast<int>(items.size()));
    dut.Start();
    dut.Stop();
    batches_ = dut.batches();
    return rec.seen;
  }

  // each reply OK with exactly its request's rows, the bits of that request scored on its own
  // (requests k of sizes[k] rows, consecutive from row 0), whatever it was batched or sliced with
  void ExpectEachReplyIsItsRequestAlone(const std::map<int64_t, Seen>& seen, const std::vector<int>& sizes,
                                        const std::function<const RewardModel&(int)>& model_of) const {
    ASSERT_EQ(seen.size(), sizes.size());
    int first = 0;
    for (int k = 0; k < static_cast<int>(sizes.size()); ++k) {
      const Reply& reply = seen.at(k).reply;
      ASSERT_EQ(reply.status, Reply::STATUS_OK) << reply.error;
      ASSERT_EQ(reply.rows, sizes[k]);
      const Reply alone =
          ScoreRequest(testing_support::MakeRequest(e_.obs, e_.act, k, "c", "m", first, sizes[k]), model_of(k));
      EXPECT_EQ(reply.omega, alone.omega) << "request " << k;
      EXPECT_EQ(reply.reward, alone.reward) << "request " << k;
      first += sizes[k];
    }
  }

  testing_support::ExpertRows e_;
  std::shared_ptr<const RewardModel> model_a_, model_b_;
  int64_t batches_ = 0;
};

TEST_F(BatcherTest, OneClientsRequestsAreSlicedInArrivalOrderUnderTheRowCap) {
  BatchingConfig config;
  config.max_batch_rows = 100;
  config.max_batch_ms = 0;  // the row cap alone
  config.workers = 1;
  std::vector<Batcher::Item> items;
  items.push_back(Item(0, 0, 60, model_a_));
  items.push_back(Item(1, 60, 60, model_a_));
  items.push_back(Item(2, 120, 30, model_b_));
  items.push_back(Item(3, 150, 30, model_a_));
  items.push_back(Item(4, 180, 250, model_a_));  // over the cap: scored in slices
  items.push_back(Item(5, 430, 10, model_a_));
  const auto seen = Run(config, std::move(items));
  ASSERT_EQ(seen.size(), 6u);
  // one client: its requests in arrival order, a batch ending at the cap or at a model change:
  // [0, 1 (40 rows)] [1 (20)] [2 (model b)] [3, 4 (70)] [4 (100)] [4 (80), 5]. Within a batch the
  // whole small requests (0, 3, 5: at most kSmallRequestRows) are scored first, in a call of their
  // own, so 5 is answered before the last slice of 4; a batch of small requests alone (2) is one
  // call: 9 Score calls
  for (int k = 1; k < 5; ++k) EXPECT_LT(seen.at(k - 1).order, seen.at(k).order) << k;
  EXPECT_LT(seen.at(5).order, seen.at(4).order);
  EXPECT_EQ(seen.at(0).batch_rows, 60);
  EXPECT_EQ(seen.at(1).batch_rows, 40);
  EXPECT_EQ(seen.at(2).batch_rows, 30);
  EXPECT_EQ(seen.at(3).batch_rows, 30);
  EXPECT_EQ(seen.at(4).batch_rows, 100);
  EXPECT_EQ(seen.at(5).batch_rows, 10);
  EXPECT_EQ(batches_, 9);
}

TEST_F(BatcherTest, EveryReplyHoldsExactlyItsOwnRows) {
  BatchingConfig config;
  config.max_batch_rows = 1000;
  config.max_batch_ms = 0;
  config.workers = 1;
  std::vector<Batcher::Item> items;
  const std::vector<int> sizes = {1, 17, 240, 3, 100, 0, 239};
  int first = 0;
  for (int k = 0; k < 7; ++k) {
    items.push_back(Item(k, first, sizes[k], k == 3 ? model_b_ : model_a_));
    first += sizes[k];
  }
  ExpectEachReplyIsItsRequestAlone(Run(config, std::move(items)), sizes,
                                   [&](int k) -> const RewardModel& { return k == 3 ? *model_b_ : *model_a_; });
  // one client's requests in arrival order: model a's first three (the small 1 and 17 rows in a
  // call of their own, then 240), b's, a's last three (the empty one answered at once)
  EXPECT_EQ(batches_, 4);
}

TEST_F(BatcherTest, SlicesOfEveryShapeGiveTheBitsOfTheRequestScoredAlone) {
  BatchingConfig config;
  config.max_batch_rows = 7;  // every request cut into many slices, at odd offsets
  config.max_batch_ms = 0;
  config.scheduling.quantum_rows = 3;
  config.workers = 2;  // slices of one request on both workers at once
  std::vector<Batcher::Item> items;
  const std::vector<int> sizes = {1, 17, 240, 5, 100, 239};
  int first = 0;
  for (int k = 0; k < 6; ++k) {
    items.push_back(Item(k, first, sizes[k], model_a_, "client" + std::to_string(k % 3)));
    first += sizes[k];
  }
  const auto seen = Run(config, std::move(items));
  ExpectEachReplyIsItsRequestAlone(seen, sizes, [&](int) -> const RewardModel& { return *model_a_; });
  for (const auto& [id, s] : seen) EXPECT_LE(s.batch_rows, 7) << "request " << id;
}

TEST_F(BatcherTest, ASmallClientIsAnsweredBeforeABigClientsBacklog) {
  BatchingConfig config;
  config.max_batch_rows = 1024;
  config.max_batch_ms = 0;
  config.workers = 1;
  std::vector<Batcher::Item> items;
  for (int k = 0; k < 8; ++k) items.push_back(Item(k, 0, 900, model_a_, "greedy"));
  items.push_back(Item(100, 900, 64, model_a_, "polite"));
  const auto seen = Run(config, std::move(items));
  ASSERT_EQ(seen.size(), 9u);
  // fair queuing: the polite rows go into the first batch beside the greedy ones, and are
  // scored there first, in a call of their own (64 rows), so they do not wait for 960 greedy rows
  EXPECT_EQ(seen.at(100).order, 0);
  EXPECT_EQ(seen.at(100).batch_rows, 64);
  for (int k = 0; k < 8; ++k) EXPECT_EQ(seen.at(k).reply.status, Reply::STATUS_OK);
}

// the split of a batch: whole small requests, the smallest first up to kSmallHeadRows rows, are
// scored in a call of their own and answered before the batch's other rows are scored; a small
// request's rows beyond the head, and slices of large requests, stay in the rest; bits as alone
TEST_F(BatcherTest, SmallRequestsOfABatchAreScoredAndAnsweredBeforeItsLargeRows) {
  BatchingConfig config;
  config.max_batch_rows = 4096;
  config.max_batch_ms = 0;
  config.scheduling.quantum_rows = 4096;  // one batch takes every queue whole
  config.workers = 1;
  // a large request, small ones of 64, 1, 40 and 30 rows (smallest first, 1 + 30 + 40 = 71 rows
  // fit the 128-row head and 64 does not) and one of 65 rows (not small)
  const std::vector<int> sizes = {600, 64, 1, 40, 30, 65};  // 800 of the 1000 expert rows
  static_assert(kSmallRequestRows == 64 && kSmallHeadRows == 128, "the sizes above assume these bounds");
  std::vector<Batcher::Item> items;
  int first = 0;
  for (int k = 0; k < static_cast<int>(sizes.size()); ++k) {
    items.push_back(Item(k, first, sizes[k], model_a_, "client" + std::to_string(k)));
    first += sizes[k];
  }
  const auto seen = Run(config, std::move(items));
  ExpectEachReplyIsItsRequestAlone(seen, sizes, [&](int) -> const RewardModel& { return *model_a_; });
  // the head (1, 30, 40 rows) answered first, then the rest (600, 64, 65) in one call
  for (const int small : {2, 3, 4}) {
    EXPECT_EQ(seen.at(small).batch_rows, 71) << small;
    for (const int large : {0, 1, 5}) EXPECT_LT(seen.at(small).order, seen.at(large).order) << small << " " << large;
  }
  for (const int large : {0, 1, 5}) EXPECT_EQ(seen.at(large).batch_rows, 600 + 64 + 65) << large;
  EXPECT_EQ(batches_, 2);
  // the rest's compute includes the head it waited for
  EXPECT_GE(seen.at(0).reply.compute_us, seen.at(2).reply.compute_us);
}

TEST_F(BatcherTest, ARequestPastItsDeadlineIsAnsweredUnscored) {
  BatchingConfig config;
  config.workers = 1;
  std::vector<Batcher::Item> items;
  items.push_back(Item(0, 0, 50, model_a_));
  items.back().deadline = Batcher::Clock::now() - std::chrono::milliseconds(1);
  items.push_back(Item(1, 50, 50, model_a_));
  items.back().deadline = Batcher::Clock::now() + std::chrono::hours(1);
  Recorder rec;
  Batcher dut(config, rec.Sink());
  for (auto& it : items) ASSERT_TRUE(dut.Submit(std::move(it)).admitted);
  dut.Start();
  dut.Stop();
  ASSERT_EQ(rec.seen.size(), 2u);
  EXPECT_EQ(rec.seen.at(0).reply.status, Reply::STATUS_DEADLINE_EXCEEDED);
  EXPECT_EQ(rec.seen.at(0).reply.rows, 0);
  EXPECT_NE(rec.seen.at(0).reply.error.find("deadline"), std::string::npos);
  EXPECT_EQ(rec.seen.at(1).reply.status, Reply::STATUS_OK);
  EXPECT_EQ(dut.expired(), 1);
  EXPECT_EQ(dut.batches(), 1);  // only the live request was scored
  EXPECT_EQ(dut.tenants().at("c").expired, 1);
  EXPECT_EQ(dut.in_flight(), 0);
}

TEST_F(BatcherTest, AClientWithinItsShareTakesTheRoomOfAnOverShareClientsQueuedRequest) {
  BatchingConfig config;
  config.workers = 1;
  config.scheduling.max_in_flight = 2;
  config.scheduling.tenant_max_in_flight = 4;
  Recorder rec;
  Batcher dut(config, rec.Sink());
  ASSERT_TRUE(dut.Submit(Item(0, 0, 10, model_a_, "greedy")).admitted);
  ASSERT_TRUE(dut.Submit(Item(1, 10, 10, model_a_, "greedy")).admitted);
  const Admission refused = dut.Submit(Item(2, 20, 10, model_a_, "greedy"));
  EXPECT_FALSE(refused.admitted);
  EXPECT_NE(refused.reason.find("fair share"), std::string::npos) << refused.reason;
  const Admission polite = dut.Submit(Item(3, 30, 10, model_a_, "polite"));
  EXPECT_TRUE(polite.admitted) << polite.reason;
  // the greedy client's newest queued request was answered at once
  {
    std::lock_guard<std::mutex> lock(rec.mutex);
    ASSERT_EQ(rec.seen.count(1), 1u);
    EXPECT_EQ(rec.seen.at(1).reply.status, Reply::STATUS_REJECTED_OVERLOADED);
    EXPECT_NE(rec.seen.at(1).reply.error.find("preempted"), std::string::npos);
  }
  dut.Start();
  dut.Stop();
  EXPECT_EQ(rec.seen.at(0).reply.status, Reply::STATUS_OK);
  EXPECT_EQ(rec.seen.at(3).reply.status, Reply::STATUS_OK);
  EXPECT_EQ(rec.seen.at(2).reply.status, Reply::STATUS_REJECTED_OVERLOADED);  // refused at Submit
  EXPECT_NE(rec.seen.at(2).reply.error.find("fair share"), std::string::npos) << rec.seen.at(2).reply.error;
  EXPECT_EQ(dut.preempted(), 1);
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

// a request's wait in the server's socket (Item::socket_wait) is part of its queue time, but the
// batch delay runs from the read: a lone request that lay 300 ms in the socket still waits the
// 300 ms delay for company, and its reply's queue_us counts both (backdating its arrival by the
// socket wait would end the delay at once: about 300,000 us)
TEST_F(BatcherTest, TheSocketWaitCountsInTheQueueTimeAndTheBatchDelayRunsFromTheRead) {
  BatchingConfig config;
  config.max_queue_delay_us = 300'000;
  config.workers = 1;
  std::mutex mutex;
  std::condition_variable answered;
  std::vector<Reply> replies;
  Batcher dut(config, [&](Reply& r, const Batcher::Item&, int) {
    std::lock_guard<std::mutex> lock(mutex);
    replies.push_back(r);
    answered.notify_all();
  });
  dut.Start();
  Batcher::Item item = Item(0, 0, 5, model_a_);
  item.socket_wait = std::chrono::milliseconds(300);
  dut.Submit(std::move(item));
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(answered.wait_for(lock, std::chrono::seconds(10), [&] { return !replies.empty(); }));
  }
  dut.Stop();
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].status, Reply::STATUS_OK);
  EXPECT_GE(replies[0].queue_us, 599'000);
}

// the remaining slices of a request already being scored do not wait for company: the delay is
// for requests nobody has started (with only started ones queued there is no "oldest waiting";
// the worker once added the delay to time_point::max(), a signed overflow UBSan stops on)
TEST_F(BatcherTest, QueueDelayDoesNotHoldTheRestOfARequestBeingScoredInSlices) {
  BatchingConfig config;
  config.max_batch_rows = 100;
  config.max_batch_ms = 0;
  config.max_queue_delay_us = 30'000'000;  // 30 s: were the later slices held, the reply would wait that long
  config.workers = 1;
  std::mutex mutex;
  std::condition_variable answered;
  std::vector<int> batch_rows;
  bool done = false;
  Batcher dut(config, [&](Reply& reply, const Batcher::Item&, int rows) {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(reply.status, Reply::STATUS_OK) << reply.error;
    EXPECT_EQ(reply.rows, 250);
    batch_rows.push_back(rows);
    done = true;
    answered.notify_all();
  });
  dut.Start();
  ASSERT_TRUE(dut.Submit(Item(0, 0, 250, model_a_)).admitted);  // over the cap: no wait, three slices
  {
    std::unique_lock<std::mutex> lock(mutex);
    EXPECT_TRUE(answered.wait_for(lock, std::chrono::seconds(10), [&] { return done; }))
        << "the request's later slices waited for company";
  }
  dut.Stop();
  EXPECT_EQ(dut.batches(), 3);
  ASSERT_EQ(batch_rows.size(), 1u);
  EXPECT_EQ(batch_rows[0], 100);  // the largest batch the request was part of
}

// the express lane answers a light client's small request while the only worker is still busy
// (here: held in the sink of a large request's reply), bit for bit as scored alone
TEST_F(BatcherTest, TheExpressLaneAnswersASmallRequestWhileTheWorkersAreBusy) {
  BatchingConfig config;
  config.workers = 1;
  config.express_rows = 16;
  config.max_batch_ms = 0;
  std::mutex mutex;
  std::condition_variable cv;
  bool worker_held = false, release = false;
  std::map<int64_t, Reply> seen;
  Batcher dut(config, [&](Reply& reply, const Batcher::Item&, int) {
    std::unique_lock<std::mutex> lock(mutex);
    seen[reply.request_id] = reply;
    if (reply.request_id == 0) {  // the worker, with the large request's reply: held
      worker_held = true;
      cv.notify_all();
      cv.wait_for(lock, std::chrono::seconds(30), [&] { return release; });
    }
    cv.notify_all();
  });
  dut.Start();
  ASSERT_TRUE(dut.Submit(Item(0, 0, 300, model_a_, "big")).admitted);
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return worker_held; }));
  }
  ASSERT_TRUE(dut.Submit(Item(1, 300, 3, model_a_, "light")).admitted);
  bool answered = false;
  {
    std::unique_lock<std::mutex> lock(mutex);
    answered = cv.wait_for(lock, std::chrono::seconds(30), [&] { return seen.count(1) > 0; });
    release = true;
  }
  cv.notify_all();
  dut.Stop();
  ASSERT_TRUE(answered) << "the small request waited for the busy worker";
  EXPECT_EQ(dut.express_batches(), 1);
  const Reply alone = ScoreRequest(testing_support::MakeRequest(e_.obs, e_.act, 1, "light", "m", 300, 3), *model_a_);
  ASSERT_EQ(seen.at(1).status, Reply::STATUS_OK) << seen.at(1).error;
  EXPECT_EQ(seen.at(1).omega, alone.omega);
  EXPECT_EQ(seen.at(1).reward, alone.reward);
}

// Flush (the receive thread, after a read): what the read brought, when it is all that is queued,
// is scored on the calling thread up to inline_rows in the fair queue's order and the rest handed
// to a worker; with anything older queued, or before the model's rate is known, all of it is
// handed over; replies are the bits of the request scored alone either way
TEST_F(BatcherTest, FlushScoresWhatOneReadBroughtOnItsOwnThreadOnlyWhenNothingElseIsQueued) {
  BatchingConfig config;
  config.workers = 1;
  config.express_rows = 0;
  config.inline_rows = 4;
  // any measured rate will do (under TSan on a loaded machine 4 rows may take over 100 us): what
  // is tested is what Flush takes, not the rate's threshold
  config.inline_max_us = 1e9;
  std::mutex mutex;
  std::condition_variable cv;
  std::map<int64_t, Reply> seen;
  std::map<int64_t, std::thread::id> on;
  bool hold = false, held = false;
  Batcher dut(config, [&](Reply& reply, const Batcher::Item&, int) {
    std::unique_lock<std::mutex> lock(mutex);
    seen[reply.request_id] = reply;
    on[reply.request_id] = std::this_thread::get_id();
    cv.notify_all();
    if (reply.request_id == 10 && hold) {  // the worker, with the large request's reply: held
      held = true;
      cv.wait_for(lock, std::chrono::seconds(30), [&] { return !hold; });
    }
  });
  const auto wait_for = [&](int64_t id) {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, std::chrono::seconds(30), [&] { return seen.count(id) > 0; });
  };
  const auto expect_alone = [&](int64_t id, const std::string& client, int first, int rows) {
    std::lock_guard<std::mutex> lock(mutex);
    const Reply alone = ScoreRequest(testing_support::MakeRequest(e_.obs, e_.act, id, client, "m", first, rows), *model_a_);
    ASSERT_EQ(seen.at(id).status, Reply::STATUS_OK) << seen.at(id).error;
    EXPECT_EQ(seen.at(id).omega, alone.omega) << "request " << id;
    EXPECT_EQ(seen.at(id).reward, alone.reward) << "request " << id;
  };
  const std::thread::id self = std::this_thread::get_id();
  dut.Start();
  EXPECT_EQ(dut.Flush(), 0);  // nothing submitted

  // the model's rate is not known yet: handed over (the worker's batch measures it)
  ASSERT_TRUE(dut.Submit(Item(1, 0, 3, model_a_, "a"), Batcher::Wake::kAtFlush).admitted);
  EXPECT_EQ(dut.Flush(), 0);
  ASSERT_TRUE(wait_for(1));
  ASSERT_TRUE(dut.Submit(Item(2, 0, 512, model_a_, "a")).admitted);  // a larger batch: a steadier rate
  ASSERT_TRUE(wait_for(2));

  // one read of two 3-row requests of two new clients: the first turn (the first to arrive) here,
  // the second (4 rows at most here) to the worker
  ASSERT_TRUE(dut.Submit(Item(3, 10, 3, model_a_, "c"), Batcher::Wake::kAtFlush).admitted);
  ASSERT_TRUE(dut.Submit(Item(4, 20, 3, model_a_, "d"), Batcher::Wake::kAtFlush).admitted);
  EXPECT_EQ(dut.Flush(), 1);
  ASSERT_TRUE(wait_for(3));
  ASSERT_TRUE(wait_for(4));
  EXPECT_EQ(dut.inline_batches(), 1);
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(on.at(1) == self, false) << "scored before the model's rate was known";
    EXPECT_EQ(on.at(3) == self, true) << "the read's first turn was not scored by Flush";
    EXPECT_EQ(on.at(4) == self, false) << "Flush scored beyond inline_rows";
  }
  expect_alone(1, "a", 0, 3);
  expect_alone(3, "c", 10, 3);
  expect_alone(4, "d", 20, 3);

  // an older request queued behind a busy worker: the read's small request waits its turn there
  {
    std::lock_guard<std::mutex> lock(mutex);
    hold = true;
  }
  ASSERT_TRUE(dut.Submit(Item(10, 0, 300, model_a_, "big")).admitted);
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return held; }));
  }
  ASSERT_TRUE(dut.Submit(Item(11, 300, 200, model_a_, "big")).admitted);  // queued: the worker is held
  ASSERT_TRUE(dut.Submit(Item(12, 600, 2, model_a_, "light"), Batcher::Wake::kAtFlush).admitted);
  EXPECT_EQ(dut.Flush(), 0);
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(seen.count(12), 0u) << "answered while an older request was queued";
    hold = false;
  }
  cv.notify_all();
  ASSERT_TRUE(wait_for(11));
  ASSERT_TRUE(wait_for(12));
  dut.Stop();
  EXPECT_EQ(dut.inline_batches(), 1);
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(on.at(12) == self, false);
  }
  expect_alone(12, "light", 600, 2);
}

// anticipation on threads: a pipelining client behind the big one that stops sending holds the
// big client's remaining rows for the wait (200 ms here) after its last arrival, no longer: every
// request is answered, the big one's last no sooner than the wait's end, and bit-identical
TEST_F(BatcherTest, AClientWaitedForThatStopsSendingHoldsTheOthersOnlyForTheWait) {
  BatchingConfig config;
  config.workers = 1;
  config.max_batch_ms = 0;
  config.scheduling.quantum_rows = 64;
  config.scheduling.anticipation_us = 200000;
  std::mutex mutex;
  std::condition_variable cv;
  std::map<int64_t, std::pair<Reply, Batcher::Clock::time_point>> seen;
  Batcher dut(config, [&](Reply& reply, const Batcher::Item&, int) {
    std::lock_guard<std::mutex> lock(mutex);
    seen[reply.request_id] = {reply, Batcher::Clock::now()};
    cv.notify_all();
  });
  // the small client's two 1-row requests (the second beside the first: pipelining), then the
  // big one's 512 rows, all before the worker starts
  ASSERT_TRUE(dut.Submit(Item(0, 0, 1, model_a_, "small")).admitted);
  Batcher::Item second = Item(1, 1, 1, model_a_, "small");
  const auto last_arrival = second.received;
  ASSERT_TRUE(dut.Submit(std::move(second)).admitted);
  ASSERT_TRUE(dut.Submit(Item(2, 2, 512, model_a_, "big")).admitted);
  dut.Start();
  bool all = false;
  {
    std::unique_lock<std::mutex> lock(mutex);
    all = cv.wait_for(lock, std::chrono::seconds(60), [&] { return seen.size() == 3; });
  }
  dut.Stop();
  ASSERT_TRUE(all) << "a request was never answered: the wait did not end";
  EXPECT_GE(seen.at(2).second - last_arrival, std::chrono::milliseconds(200))
      << "the big client's rows were not held for the small client on its way";
  const Reply alone = ScoreRequest(testing_support::MakeRequest(e_.obs, e_.act, 2, "big", "m", 2, 512), *model_a_);
  ASSERT_EQ(seen.at(2).first.status, Reply::STATUS_OK) << seen.at(2).first.error;
  EXPECT_EQ(seen.at(2).first.omega, alone.omega);
  EXPECT_EQ(seen.at(2).first.reward, alone.reward);
}

using testing_support::NiceOfThreads;

TEST_F(BatcherTest, ScoringThreadsRunBelowTheRestOfTheServer) {
  errno = 0;
  const int base = getpriority(PRIO_PROCESS, 0);  // this (the main) thread's
  ASSERT_EQ(errno, 0);
  if (base > 19 - 7) GTEST_SKIP() << "the test runs at nice " << base << ": no room to lower a thread by 7";
  for (const int nice : {0, 7}) {
    BatchingConfig config;
    config.workers = 2;
    config.scoring_nice = nice;
    std::mutex mutex;
    std::map<int64_t, Reply> seen;
    Batcher dut(config, [&](Reply& reply, const Batcher::Item&, int) {
      std::lock_guard<std::mutex> lock(mutex);
      seen[reply.request_id] = reply;
    });
    dut.Start();
    ASSERT_TRUE(dut.Submit(Item(0, 0, 900, model_a_)).admitted);  // blocks for TBB's workers
    // each batch worker lowers itself first thing, before it waits for work: both, in time
    std::vector<int> batch;
    for (int k = 0; k < 1000; ++k) {
      batch = NiceOfThreads("evb-batch");
      std::lock_guard<std::mutex> lock(mutex);
      if (seen.count(0) && batch.size() == 2 && batch[0] == base + nice && batch[1] == base + nice) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_EQ(batch, std::vector<int>(2, base + nice)) << "scoring_nice " << nice;
    EXPECT_EQ(NiceOfThreads("evb-express"), std::vector<int>{base}) << "the express lane keeps the priority";
    dut.Stop();
    ASSERT_EQ(seen.at(0).status, Reply::STATUS_OK) << seen.at(0).error;
    EXPECT_EQ(seen.at(0).omega,
              ScoreRequest(testing_support::MakeRequest(e_.obs, e_.act, 0, "c", "m", 0, 900), *model_a_).omega);
  }
  errno = 0;
  EXPECT_EQ(getpriority(PRIO_PROCESS, 0), base) << "the calling thread's priority changed";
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
  c = BatchingConfig{};
  c.max_batch_ms = -1;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c = BatchingConfig{};
  c.express_rows = kSmallHeadRows + 1;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c = BatchingConfig{};
  c.inline_rows = kSmallHeadRows + 1;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c.inline_rows = -1;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c = BatchingConfig{};
  c.inline_max_us = 0;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c = BatchingConfig{};
  c.scoring_nice = 20;
  EXPECT_THROW(Batcher(c, sink), InputError);
  c.scoring_nice = -1;
  EXPECT_THROW(Batcher(c, sink), InputError);
}

}  // namespace
}  // namespace evb::server
