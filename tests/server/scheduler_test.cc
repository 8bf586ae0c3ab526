// The scheduler on its own, with a fake clock: fair queuing on rows across tenants, row
// slices of large jobs, one model per batch, deadlines, priorities with their starvation bound,
// and per-tenant admission with preemption of over-share tenants.
#include "server/scheduler.h"

#include <gtest/gtest.h>

#include <map>
#include <numeric>
#include <random>
#include <set>

namespace evb::server {
namespace {

using Clock = Scheduler::Clock;

const int kModels[2] = {0, 0};
const void* const A = &kModels[0];  // model identities are addresses
const void* const B = &kModels[1];

Scheduler::SliceRows Fixed(int64_t rows) {
  return [rows](const void*) { return rows; };
}

class SchedulerTest : public ::testing::Test {
 protected:
  Admission Add(Scheduler& s, const std::string& tenant, int64_t rows, const void* model = A,
                Priority priority = Priority::kBulk, Clock::time_point deadline = Clock::time_point::max(),
                Clock::time_point arrival = {}) {
    Scheduler::JobSpec j;
    j.arrival = arrival;
    j.id = next_id_++;
    j.tenant = tenant;
    j.model = model;
    j.rows = rows;
    j.priority = priority;
    j.deadline = deadline;
    tenant_of_[j.id] = tenant;
    rows_of_[j.id] = rows;
    return s.Admit(j);
  }
  uint64_t last_id() const { return next_id_ - 1; }
  // a bulk job of model A received at `at`
  Admission AddAt(Scheduler& s, const std::string& tenant, int64_t rows, Clock::time_point at) {
    return Add(s, tenant, rows, A, Priority::kBulk, Clock::time_point::max(), at);
  }
  static Clock::time_point::duration Us(int64_t us) { return std::chrono::microseconds(us); }
  // 256-row quanta, this anticipation, and "greedy" with 8 jobs of 1024 rows received at t0
  Scheduler GreedyBacklog(int64_t anticipation_us) {
    SchedulerConfig c;
    c.quantum_rows = 256;
    c.anticipation_us = anticipation_us;
    Scheduler s(c);
    for (int i = 0; i < 8; ++i) EXPECT_TRUE(AddAt(s, "greedy", 1024, t0_).admitted);
    return s;
  }

  // a, b and c each with `jobs` queued jobs of 1024 rows, and a scheduler of 256-row quanta
  Scheduler Backlogged(int jobs) {
    SchedulerConfig c;
    c.quantum_rows = 256;
    Scheduler s(c);
    for (const char* t : {"a", "b", "c"})
      for (int i = 0; i < jobs; ++i) EXPECT_TRUE(Add(s, t, 1024).admitted);
    return s;
  }

  // rows per tenant in one batch
  std::map<std::string, int64_t> RowsByTenant(const ScheduledBatch& b) const {
    std::map<std::string, int64_t> m;
    for (const Slice& s : b.slices) m[tenant_of_.at(s.job)] += s.end - s.begin;
    return m;
  }

  // runs batches until nothing is queued, releasing jobs whose rows are all handed out
  std::vector<ScheduledBatch> Drain(Scheduler& s, int64_t slice_rows, int max_batches = 100000) {
    std::vector<ScheduledBatch> out;
    std::map<uint64_t, int64_t> done;
    for (int i = 0; i < max_batches && s.queued() > 0; ++i) {
      ScheduledBatch b = s.Next(t0_, Fixed(slice_rows));
      for (const Slice& sl : b.slices)
        if ((done[sl.job] += sl.end - sl.begin) == rows_of_.at(sl.job)) s.Release(sl.job);
      for (uint64_t e : b.expired) s.Release(e);
      out.push_back(std::move(b));
    }
    return out;
  }

  Clock::time_point t0_ = Clock::time_point() + std::chrono::hours(1);
  uint64_t next_id_ = 1;
  std::map<uint64_t, std::string> tenant_of_;
  std::map<uint64_t, int64_t> rows_of_;
};

TEST_F(SchedulerTest, ASmallRequestIsInTheNextBatchBesideAGreedyBacklog) {
  SchedulerConfig c;
  c.quantum_rows = 256;
  Scheduler s(c);
  for (int i = 0; i < 32; ++i) ASSERT_TRUE(Add(s, "greedy", 4096).admitted);
  ScheduledBatch first = s.Next(t0_, Fixed(1024));
  EXPECT_EQ(first.rows(), 1024);
  EXPECT_EQ(RowsByTenant(first)["greedy"], 1024);

  ASSERT_TRUE(Add(s, "polite", 64).admitted);
  const uint64_t polite = last_id();
  ScheduledBatch next = s.Next(t0_, Fixed(1024));
  auto by = RowsByTenant(next);
  EXPECT_EQ(by["polite"], 64) << "the polite job waited behind the greedy backlog";
  EXPECT_EQ(next.rows(), 1024);  // the batch is filled with greedy rows around it
  bool whole = false;
  for (const Slice& sl : next.slices)
    if (sl.job == polite) whole = sl.begin == 0 && sl.end == 64;
  EXPECT_TRUE(whole);
}

// fair queuing by virtual time: a tenant coming back from idle starts at the class's clock, so a
// small job of it goes first in the next batch (the backlogged tenants are ahead of the clock by
// what they were just served); with more than a quantum it takes its turns like the others, a
// quantum at a time, and gets no credit for having been idle
TEST_F(SchedulerTest, ATenantBackFromIdleGoesFirstOnlyAsFarAsItIsBehind) {
  Scheduler s = Backlogged(8);
  // one quantum per batch: a, b, c (virtual times 0, ties in activation order), each then at 256
  for (const char* t : {"a", "b", "c"}) EXPECT_EQ(RowsByTenant(s.Next(t0_, Fixed(256)))[t], 256);
  // a small job of an idle tenant (virtual time: the clock, 0) is in the very next batch, first
  ASSERT_TRUE(Add(s, "sparse", 16).admitted);
  ScheduledBatch next = s.Next(t0_, Fixed(256));
  ASSERT_FALSE(next.slices.empty());
  EXPECT_EQ(tenant_of_.at(next.slices.front().job), "sparse");
  auto by = RowsByTenant(next);
  EXPECT_EQ(by["sparse"], 16);
  EXPECT_EQ(by["a"], 240);  // then the least virtual time, a (the first activated of a, b, c)
  // back again with 600 rows: it starts at the clock (256, where a's last turn started), beside
  // b and c at 256 and a at 496, and activated last it goes after b and c, a quantum at a time
  ASSERT_TRUE(Add(s, "sparse", 600).admitted);
  EXPECT_EQ(RowsByTenant(s.Next(t0_, Fixed(256)))["b"], 256);
  EXPECT_EQ(RowsByTenant(s.Next(t0_, Fixed(256)))["c"], 256);
  by = RowsByTenant(s.Next(t0_, Fixed(256)));
  EXPECT_EQ(by["sparse"], 256);
  EXPECT_EQ(by.size(), 1u);
  // a (496) is now the furthest behind
  EXPECT_EQ(RowsByTenant(s.Next(t0_, Fixed(256)))["a"], 256);
}

// a client whose window is under a quantum and who sends again as soon as its rows are handed
// out empties its queue at every turn; were it first in every batch it came back to, it would
// take its window in every batch (twice a's rows here). Coming back, it starts at the clock,
// not before: over many batches it gets about what each backlogged client gets
TEST_F(SchedulerTest, AClientRefillingASmallWindowGetsNoMoreThanAQuantumPerRound) {
  SchedulerConfig c;
  c.quantum_rows = 256;
  Scheduler s(c);
  for (const char* t : {"a", "b"})
    for (int i = 0; i < 64; ++i) ASSERT_TRUE(Add(s, t, 1024).admitted);
  std::map<std::string, int64_t> total;
  uint64_t small_job = 0;
  bool small_queued = false;
  for (int batch = 0; batch < 60; ++batch) {
    if (!small_queued) {
      ASSERT_TRUE(Add(s, "small", 128).admitted);
      small_job = last_id();
      small_queued = true;
    }
    const ScheduledBatch next = s.Next(t0_, Fixed(256));
    for (const auto& [t, rows] : RowsByTenant(next)) total[t] += rows;
    for (const Slice& sl : next.slices)
      if (sl.job == small_job && sl.end == 128) {
        s.Release(small_job);  // answered: the client sends its next one before the next batch
        small_queued = false;
      }
  }
  // 60 batches of 256 rows: about a third each
  EXPECT_EQ(total["a"] + total["b"] + total["small"], 60 * 256);
  EXPECT_LE(total["small"], total["a"] + 256) << "small took a fresh turn in more than one batch per round";
  EXPECT_GT(total["small"], 0);
}

// a light client (one row at a time, far below its share) that sends again as soon as its row
// is handed out is in every batch, first: its virtual time stays behind the backlogged tenants'
// (a round robin that lets it go first once per round would make it wait a round in between)
TEST_F(SchedulerTest, ALightClientBelowItsShareIsInEveryBatch) {
  Scheduler s = Backlogged(16);
  for (int batch = 0; batch < 40; ++batch) {
    ASSERT_TRUE(Add(s, "light", 1).admitted);
    const uint64_t job = last_id();
    const ScheduledBatch next = s.Next(t0_, Fixed(512));
    ASSERT_FALSE(next.slices.empty());
    EXPECT_EQ(next.slices.front().job, job) << "batch " << batch;
    s.Release(job);
  }
}

// the express lane takes the fair queue's own next turns, only sooner: a light tenant's 1-row
// request beside a backlog, whole, and nothing when the next turn is a large or started job
TEST_F(SchedulerTest, TheExpressTurnIsTheQueuesNextTurnWhenThatIsASmallWholeJob) {
  Scheduler s = Backlogged(4);
  for (const char* t : {"a", "b", "c"}) EXPECT_EQ(RowsByTenant(s.Next(t0_, Fixed(256)))[t], 256);
  EXPECT_TRUE(s.NextExpress(t0_, 16, 128).slices.empty()) << "the next turn is a 1024-row job";
  ASSERT_TRUE(Add(s, "light", 1).admitted);
  const uint64_t light = last_id();
  const ScheduledBatch express = s.NextExpress(t0_, 16, 128);
  ASSERT_EQ(express.slices.size(), 1u);
  EXPECT_EQ(express.slices[0].job, light);
  EXPECT_EQ(express.slices[0].begin, 0);
  EXPECT_EQ(express.slices[0].end, 1);
  EXPECT_EQ(express.model, A);
  EXPECT_TRUE(s.NextExpress(t0_, 16, 128).slices.empty());
  // charged as Next charges it: the tenants' rows so far
  EXPECT_EQ(s.tenants().at("light").rows, 1);
  // a small job is not taken once a worker started it (its rest goes with the workers)
  ASSERT_TRUE(Add(s, "sliced", 12).admitted);
  const ScheduledBatch part = s.Next(t0_, Fixed(8));
  ASSERT_EQ(RowsByTenant(part)["sliced"], 8);
  EXPECT_TRUE(s.NextExpress(t0_, 16, 128).slices.empty()) << "the rest of a started job went express";
}

// over many express turns a light tenant with a deep queue of 1-row jobs gets no more than the
// fair queue gives it: once its virtual time passes the backlogged tenant's next finish tag the
// express lane stops, and the backlogged tenant's quantum comes next
TEST_F(SchedulerTest, TheExpressLaneGivesALightTenantNoMoreThanItsTurns) {
  SchedulerConfig c;
  c.quantum_rows = 256;
  c.max_in_flight = c.tenant_max_in_flight = 1000;
  Scheduler s(c);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(Add(s, "a", 1024).admitted);
  for (int i = 0; i < 400; ++i) ASSERT_TRUE(Add(s, "light", 1).admitted);
  int64_t express_rows = 0;
  for (;;) {
    const ScheduledBatch b = s.NextExpress(t0_, 16, 128);
    if (b.slices.empty()) break;
    EXPECT_LE(b.rows(), 128);
    for (const Slice& sl : b.slices) {
      EXPECT_EQ(tenant_of_.at(sl.job), "light");
      s.Release(sl.job);
    }
    express_rows += b.rows();
  }
  // both start at virtual time 0; a's turn ends at 256, light's 1-row turns up to it (the tie
  // at 256 goes to a, activated first)
  EXPECT_EQ(express_rows, 255);
  EXPECT_EQ(RowsByTenant(s.Next(t0_, Fixed(256)))["a"], 256);
}

// a small job whose deadline has passed is not scored by the express lane either: it stays
// for the workers' Next, which answers it expired
TEST_F(SchedulerTest, TheExpressLaneLeavesAnExpiredJobToExpire) {
  SchedulerConfig c;
  Scheduler s(c);
  ASSERT_TRUE(Add(s, "late", 4, A, Priority::kBulk, t0_ - std::chrono::milliseconds(1)).admitted);
  const uint64_t late = last_id();
  EXPECT_TRUE(s.NextExpress(t0_, 16, 128).slices.empty());
  const ScheduledBatch b = s.Next(t0_, Fixed(256));
  EXPECT_TRUE(b.slices.empty());
  ASSERT_EQ(b.expired.size(), 1u);
  EXPECT_EQ(b.expired[0], late);
}

TEST_F(SchedulerTest, LargeJobsAreHandedOutInContiguousSlicesCoveringEveryRowOnce) {
  SchedulerConfig c;
  c.quantum_rows = 300;  // not a divisor of anything below: slices of odd sizes
  Scheduler s(c);
  std::vector<uint64_t> ids;
  for (int64_t rows : {4096, 1, 777, 5000}) {
    ASSERT_TRUE(Add(s, std::string("t").append(std::to_string(rows)), rows).admitted);
    ids.push_back(last_id());
  }
  std::map<uint64_t, int64_t> next_begin;
  for (const ScheduledBatch& b : Drain(s, 1000)) {
    EXPECT_LE(b.rows(), 1000);
    for (const Slice& sl : b.slices) {
      EXPECT_EQ(sl.begin, next_begin[sl.job]) << "job " << sl.job << " skipped or repeated rows";
      EXPECT_GT(sl.end, sl.begin);
      next_begin[sl.job] = sl.end;
    }
  }
  for (uint64_t id : ids) EXPECT_EQ(next_begin[id], rows_of_.at(id));
  EXPECT_EQ(s.in_flight(), 0);
  EXPECT_EQ(s.in_flight_rows(), 0);
}

TEST_F(SchedulerTest, BacklogedTenantsGetEqualRowsWhateverTheirRequestSizes) {
  SchedulerConfig c;
  c.quantum_rows = 128;
  c.tenant_max_in_flight = 100000;
  c.max_in_flight = 1000000;
  c.tenant_max_rows = c.max_rows = int64_t{1} << 40;
  Scheduler s(c);
  // eight tenants of batch sizes 1 .. 4096, each with far more work than the run serves
  const std::vector<int64_t> sizes = {1, 4, 16, 64, 256, 1024, 2048, 4096};
  for (int64_t size : sizes)
    for (int64_t queued = 0; queued < 30000; queued += size) ASSERT_TRUE(Add(s, std::string("s").append(std::to_string(size)), size).admitted);
  std::map<std::string, int64_t> served;
  for (int i = 0; i < 100; ++i)
    for (auto& [t, n] : RowsByTenant(s.Next(t0_, Fixed(2048)))) served[t] += n;
  ASSERT_EQ(served.size(), sizes.size());
  int64_t lo = INT64_MAX, hi = 0;
  for (auto& [t, n] : served) {
    lo = std::min(lo, n);
    hi = std::max(hi, n);
  }
  // fair queuing: shares differ by at most a quantum plus the largest carried slice
  EXPECT_LE(hi - lo, 2 * c.quantum_rows) << "rows served from " << lo << " to " << hi;
  double sum = 0, sq = 0;
  for (auto& [t, n] : served) {
    sum += static_cast<double>(n);
    sq += static_cast<double>(n) * static_cast<double>(n);
  }
  EXPECT_GT(sum * sum / (static_cast<double>(served.size()) * sq), 0.999);  // Jain's index
}

TEST_F(SchedulerTest, ABatchHoldsOneModel) {
  Scheduler s(SchedulerConfig{});
  ASSERT_TRUE(Add(s, "x", 100, A).admitted);
  ASSERT_TRUE(Add(s, "y", 100, B).admitted);
  ASSERT_TRUE(Add(s, "z", 100, A).admitted);
  std::set<const void*> models;
  for (const ScheduledBatch& b : Drain(s, 4096)) {
    if (b.slices.empty()) continue;
    models.insert(b.model);
    auto by = RowsByTenant(b);
    if (b.model == A) {
      EXPECT_EQ(by.count("y"), 0u);
    } else {
      EXPECT_EQ(by.size(), 1u);
    }
  }
  EXPECT_EQ(models.size(), 2u);
}

TEST_F(SchedulerTest, AJobPastItsDeadlineIsNeverScored) {
  Scheduler s(SchedulerConfig{});
  const auto soon = t0_ + std::chrono::milliseconds(5);
  ASSERT_TRUE(Add(s, "late", 64, A, Priority::kBulk, soon).admitted);
  const uint64_t late = last_id();
  ASSERT_TRUE(Add(s, "fine", 64, A, Priority::kBulk, t0_ + std::chrono::seconds(5)).admitted);
  const uint64_t fine = last_id();
  ScheduledBatch b = s.Next(t0_ + std::chrono::milliseconds(6), Fixed(1024));
  ASSERT_EQ(b.expired.size(), 1u);
  EXPECT_EQ(b.expired[0], late);
  for (const Slice& sl : b.slices) EXPECT_NE(sl.job, late);
  ASSERT_EQ(b.slices.size(), 1u);
  EXPECT_EQ(b.slices[0].job, fine);
  EXPECT_EQ(s.tenants().at("late").expired, 1);
  EXPECT_EQ(s.tenants().at("late").rows, 0);
  // the expired job still holds its admission until it is answered
  EXPECT_EQ(s.in_flight(), 2);
  s.Release(late);
  s.Release(fine);
  EXPECT_EQ(s.in_flight(), 0);
}

TEST_F(SchedulerTest, AStartedJobIsFinishedEvenPastItsDeadline) {
  Scheduler s(SchedulerConfig{});
  ASSERT_TRUE(Add(s, "big", 3000, A, Priority::kBulk, t0_ + std::chrono::milliseconds(1)).admitted);
  ScheduledBatch b1 = s.Next(t0_, Fixed(1000));
  EXPECT_EQ(b1.rows(), 1000);
  ScheduledBatch b2 = s.Next(t0_ + std::chrono::seconds(1), Fixed(1000));
  EXPECT_TRUE(b2.expired.empty());
  EXPECT_EQ(b2.rows(), 1000);
}

TEST_F(SchedulerTest, HigherPrioritiesGoFirstAndALowerClassWaitsAtMostTheStarvationBound) {
  SchedulerConfig c;
  c.starvation_batches = 3;
  c.tenant_max_in_flight = c.max_in_flight = 10000;
  Scheduler s(c);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(Add(s, "bulk", 100, A, Priority::kBulk).admitted);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(Add(s, "ui", 100, A, Priority::kInteractive).admitted);
  std::string pattern;
  for (int i = 0; i < 12; ++i) {
    auto by = RowsByTenant(s.Next(t0_, Fixed(100)));
    ASSERT_EQ(by.size(), 1u);
    pattern += by.begin()->first == "ui" ? 'I' : 'b';
  }
  // interactive first; bulk after waiting 3 batches, every 4th batch
  EXPECT_EQ(pattern, "IIIbIIIbIIIb");
}

TEST_F(SchedulerTest, ATenantOverItsOwnBoundIsRefused) {
  SchedulerConfig c;
  c.tenant_max_in_flight = 2;
  c.tenant_max_rows = 1000;
  Scheduler s(c);
  EXPECT_TRUE(Add(s, "a", 10).admitted);
  EXPECT_TRUE(Add(s, "a", 10).admitted);
  Admission third = Add(s, "a", 10);
  EXPECT_FALSE(third.admitted);
  EXPECT_NE(third.reason.find("client 'a' has 2 requests"), std::string::npos) << third.reason;
  EXPECT_FALSE(Add(s, "b", 1001).admitted);  // over the row bound alone
  EXPECT_TRUE(Add(s, "b", 1000).admitted);
  EXPECT_EQ(s.tenants().at("a").rejected, 1);
  EXPECT_EQ(s.tenants().at("b").rejected, 1);
}

TEST_F(SchedulerTest, WhenFullTheTenantOverItsShareLosesNeverOneWithinIt) {
  SchedulerConfig c;
  c.max_in_flight = 8;
  c.tenant_max_in_flight = 16;  // the global bound is the one that binds
  Scheduler s(c);
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(Add(s, "greedy", 100).admitted);
  // full: the greedy tenant is refused ...
  Admission more = Add(s, "greedy", 100);
  EXPECT_FALSE(more.admitted);
  EXPECT_NE(more.reason.find("over its fair share"), std::string::npos) << more.reason;
  // ... and a newcomer within its share (8 / 2 tenants = 4) is admitted by preempting the
  // greedy tenant's newest job
  const uint64_t newest_greedy = last_id() - 1;
  for (int i = 0; i < 4; ++i) {
    Admission a = Add(s, "polite", 10);
    EXPECT_TRUE(a.admitted) << i << ": " << a.reason;
    ASSERT_EQ(a.preempted.size(), 1u);
    EXPECT_EQ(tenant_of_.at(a.preempted[0]), "greedy");
    if (i == 0) {
      EXPECT_EQ(a.preempted[0], newest_greedy);
    }
  }
  EXPECT_EQ(s.in_flight(), 8);
  // the fifth is over the polite tenant's share: refused, nothing preempted
  Admission fifth = Add(s, "polite", 10);
  EXPECT_FALSE(fifth.admitted);
  EXPECT_TRUE(fifth.preempted.empty());
  EXPECT_EQ(s.tenants().at("greedy").in_flight, 4);
  EXPECT_EQ(s.tenants().at("greedy").rejected, 1 + 4);
  EXPECT_EQ(s.tenants().at("polite").rejected, 1);
}

TEST_F(SchedulerTest, StartedJobsAreNotPreemptedAndAWithinShareTenantIsStillAdmitted) {
  SchedulerConfig c;
  c.max_in_flight = 2;
  c.tenant_max_in_flight = 2;
  Scheduler s(c);
  ASSERT_TRUE(Add(s, "greedy", 1000).admitted);
  ASSERT_TRUE(Add(s, "greedy", 1000).admitted);
  // both started: the first batch takes the first job whole, the second starts the other
  s.Next(t0_, Fixed(1000));
  s.Next(t0_, Fixed(1000));
  ASSERT_EQ(s.tenants().at("greedy").rows, 2000);
  Admission a = Add(s, "polite", 10);
  EXPECT_TRUE(a.admitted) << a.reason;
  EXPECT_TRUE(a.preempted.empty());
  EXPECT_EQ(s.in_flight(), 3);
}

TEST_F(SchedulerTest, ReleaseOfUnknownOrPreemptedJobsChangesNothing) {
  SchedulerConfig c;
  c.max_in_flight = 2;
  Scheduler s(c);
  ASSERT_TRUE(Add(s, "g", 5).admitted);
  ASSERT_TRUE(Add(s, "g", 5).admitted);
  Admission h = Add(s, "h", 5);  // full: g is over its share of 1 and loses its newest job
  ASSERT_TRUE(h.admitted);
  ASSERT_EQ(h.preempted, std::vector<uint64_t>{2});
  s.Release(2);
  s.Release(999);
  EXPECT_EQ(s.in_flight(), 2);
  EXPECT_EQ(s.queued(), 2);
}

// anticipation: a pipelining tenant (two requests in flight) whose queue runs empty while it is
// behind is waited for, up to anticipation_us after its last arrival, before a tenant ahead of it
// in virtual time is served; its next request then goes first, and when the wait ends the others
// are served again
TEST_F(SchedulerTest, APipeliningTenantBehindTheOthersIsWaitedForBoundedly) {
  Scheduler s = GreedyBacklog(1000);
  ASSERT_TRUE(AddAt(s, "small", 1, t0_).admitted);
  ASSERT_TRUE(AddAt(s, "small", 1, t0_ + Us(10)).admitted);  // beside the first: pipelining

  // small's two rows, then one greedy turn (it starts at 0, behind small at 2); the next greedy
  // turn would start at 256, ahead of small (absent, at 2): the batch stops there
  ScheduledBatch first = s.Next(t0_ + Us(20), Fixed(4096));
  auto by = RowsByTenant(first);
  EXPECT_EQ(by["small"], 2);
  EXPECT_EQ(by["greedy"], 256) << "the batch went on past a tenant behind it on its way";
  EXPECT_EQ(first.hold_until, t0_ + Us(10) + Us(1000));

  // still inside the wait: nothing, and the time to look again
  ScheduledBatch held = s.Next(t0_ + Us(500), Fixed(4096));
  EXPECT_TRUE(held.slices.empty());
  EXPECT_EQ(held.hold_until, t0_ + Us(1010));

  // its next request arrives: it keeps its place (2; it was on its way, not idle), so it is
  // served and greedy (at 512) still waits; the wait starts again from this arrival
  ASSERT_TRUE(AddAt(s, "small", 1, t0_ + Us(600)).admitted);
  ScheduledBatch next = s.Next(t0_ + Us(610), Fixed(4096));
  by = RowsByTenant(next);
  EXPECT_EQ(by["small"], 1);
  EXPECT_EQ(by["greedy"], 0);
  EXPECT_EQ(next.hold_until, t0_ + Us(1600));

  // no arrival within the wait: it counts as idle, and greedy takes whole batches again
  ScheduledBatch after = s.Next(t0_ + Us(1600), Fixed(4096));
  EXPECT_EQ(RowsByTenant(after)["greedy"], 4096);
  EXPECT_EQ(after.hold_until, Clock::time_point::max());
}

TEST_F(SchedulerTest, ATenantWithOneRequestAtATimeIsNeverWaitedFor) {
  Scheduler s = GreedyBacklog(1000);
  // one request at a time, each released before the next: latency-bound, not pipelining
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(AddAt(s, "polite", 64, t0_ + Us(100 * k)).admitted);
    const uint64_t polite = last_id();
    ScheduledBatch b = s.Next(t0_ + Us(100 * k + 1), Fixed(1024));
    EXPECT_EQ(RowsByTenant(b)["polite"], 64);
    EXPECT_EQ(b.rows(), 1024) << "the batch was held for a tenant with nothing more in flight";
    EXPECT_EQ(b.hold_until, Clock::time_point::max());
    s.Release(polite);
  }
}

TEST_F(SchedulerTest, ATenantArrivingRarelyIsNotWaitedFor) {
  Scheduler s = GreedyBacklog(1000);
  // pipelining (nothing released), but its arrivals 5 ms apart: its mean gap is over the wait
  Clock::time_point at = t0_;
  for (int k = 0; k < 40; ++k, at += Us(5000)) ASSERT_TRUE(AddAt(s, "sparse", 1, at).admitted);
  // looked at 1 us after its last arrival: recent enough, but its arrivals are too far apart
  ScheduledBatch b = s.Next(at - Us(5000) + Us(1), Fixed(1024));
  EXPECT_EQ(RowsByTenant(b)["sparse"], 40);
  EXPECT_EQ(b.rows(), 1024);
  EXPECT_EQ(b.hold_until, Clock::time_point::max());
}

TEST_F(SchedulerTest, WithoutAnticipationTheSchedulerIsWorkConserving) {
  Scheduler s = GreedyBacklog(0);
  ASSERT_TRUE(AddAt(s, "small", 1, t0_).admitted);
  ASSERT_TRUE(AddAt(s, "small", 1, t0_ + Us(10)).admitted);
  ScheduledBatch b = s.Next(t0_ + Us(20), Fixed(4096));
  EXPECT_EQ(RowsByTenant(b)["small"], 2);
  EXPECT_EQ(b.rows(), 4096);
  EXPECT_EQ(b.hold_until, Clock::time_point::max());
}

// the express lane holds a turn as Next would: a 4-row turn that starts ahead of an absent
// 1-row tenant waits, and one that starts behind it does not
TEST_F(SchedulerTest, ATurnThatEmptiesItsTenantsQueueIsNotHeld) {
  // a pipelining tenant behind, absent; the other's second turn is ahead of it but takes the
  // last rows it has queued (a paced client at half load has one request queued): it is served
  // at once, not held for the absent one
  SchedulerConfig c;
  c.quantum_rows = 256;
  c.anticipation_us = 1000;
  Scheduler s(c);
  for (int k = 0; k < 2; ++k) ASSERT_TRUE(AddAt(s, "paced", 256, t0_).admitted);
  ASSERT_TRUE(AddAt(s, "small", 1, t0_).admitted);
  ASSERT_TRUE(AddAt(s, "small", 1, t0_ + Us(10)).admitted);  // pipelining
  ScheduledBatch b = s.Next(t0_ + Us(20), Fixed(4096));
  auto by = RowsByTenant(b);
  EXPECT_EQ(by["small"], 2);
  EXPECT_EQ(by["paced"], 512) << "a turn that empties its tenant's queue waited for an absent tenant";
  EXPECT_EQ(b.hold_until, Clock::time_point::max());
  // one row more queued than a turn: backlogged, and ahead of small (at 3 after its row), so its
  // turn waits for small as any backlogged tenant's does
  ASSERT_TRUE(AddAt(s, "small", 1, t0_ + Us(30)).admitted);
  ASSERT_TRUE(AddAt(s, "paced", 257, t0_ + Us(31)).admitted);
  ScheduledBatch h = s.Next(t0_ + Us(40), Fixed(4096));
  by = RowsByTenant(h);
  EXPECT_EQ(by["small"], 1);
  EXPECT_EQ(by["paced"], 0);
  EXPECT_EQ(h.hold_until, t0_ + Us(1030));
}

TEST_F(SchedulerTest, TheExpressTurnIsHeldAsTheBatchTurnIs) {
  SchedulerConfig c;
  c.quantum_rows = 4;  // four's 16 rows queued are more than a turn: it is backlogged
  c.anticipation_us = 1000;
  Scheduler s(c);
  for (int k = 0; k < 2; ++k) ASSERT_TRUE(AddAt(s, "one", 1, t0_ + Us(k)).admitted);
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(AddAt(s, "four", 4, t0_ + Us(k)).admitted);
  // one's two 1-row jobs (finish tags 1, 2 < four's 4), then one's queue is empty; four's turn
  // at 0 starts behind one (at 2) and is served, the one at 4 waits
  ScheduledBatch e = s.NextExpress(t0_ + Us(5), 16, 128);
  auto by = RowsByTenant(e);
  EXPECT_EQ(by["one"], 2);
  EXPECT_EQ(by["four"], 4);
  EXPECT_EQ(e.hold_until, t0_ + Us(1001));
  EXPECT_TRUE(s.NextExpress(t0_ + Us(6), 16, 128).slices.empty());
  ASSERT_TRUE(AddAt(s, "one", 1, t0_ + Us(50)).admitted);
  EXPECT_EQ(RowsByTenant(s.NextExpress(t0_ + Us(51), 16, 128))["one"], 1);
}

TEST(SchedulerConfigTest, BadBoundsAreRefusedWithTheFlagName) {
  SchedulerConfig c;
  c.quantum_rows = 0;
  try {
    Scheduler s(c);
    FAIL() << "accepted quantum 0";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("--quantum-rows"), std::string::npos) << e.what();
  }
  SchedulerConfig d;
  d.anticipation_us = -1;
  try {
    Scheduler s(d);
    FAIL() << "accepted anticipation -1";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("--anticipation-us"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace evb::server

namespace evb::server {
namespace {

// queued() is a count kept as jobs enter and leave the queues; against one kept here from what
// the scheduler returns (admitted, preempted, expired, every row handed out) over a seeded random
// run of many tenants, two classes, deadlines, slices, releases and the admission bound
TEST_F(SchedulerTest, TheQueuedCountFollowsAdmissionsBatchesPreemptionsAndExpiries) {
  SchedulerConfig c;
  c.quantum_rows = 64;
  c.max_in_flight = 40;
  c.tenant_max_in_flight = 12;
  Scheduler s(c);
  std::mt19937 rng(1224);
  std::vector<std::string> names;
  for (char a = 'a'; a <= 'z'; ++a) names.push_back(std::string(2, a));
  std::set<uint64_t> queued, in_flight;
  std::map<uint64_t, int64_t> handed;
  int preemptions = 0, expiries = 0, rejections = 0, releases = 0;
  Clock::time_point now = t0_;
  for (int step = 0; step < 4000; ++step) {
    now += Us(50);
    const int action = std::uniform_int_distribution<int>(0, 9)(rng);
    if (action < 5) {
      const std::string& tenant = names[std::uniform_int_distribution<size_t>(0, names.size() - 1)(rng)];
      const int64_t rows = std::uniform_int_distribution<int64_t>(1, 300)(rng);
      const bool urgent = std::uniform_int_distribution<int>(0, 3)(rng) == 0;
      const Clock::time_point deadline =
          std::uniform_int_distribution<int>(0, 4)(rng) == 0 ? now + Us(200) : Clock::time_point::max();
      const Admission a =
          Add(s, tenant, rows, A, urgent ? Priority::kInteractive : Priority::kBulk, deadline, now);
      preemptions += static_cast<int>(a.preempted.size());
      rejections += a.admitted ? 0 : 1;
      for (uint64_t p : a.preempted) {
        queued.erase(p);
        in_flight.erase(p);
      }
      if (a.admitted) {
        queued.insert(last_id());
        in_flight.insert(last_id());
      }
    } else if (action < 9) {
      const ScheduledBatch b = s.Next(now, Fixed(std::uniform_int_distribution<int64_t>(16, 512)(rng)));
      for (const Slice& sl : b.slices)
        if ((handed[sl.job] += sl.end - sl.begin) == rows_of_.at(sl.job)) queued.erase(sl.job);
      for (uint64_t e : b.expired) queued.erase(e);
      expiries += static_cast<int>(b.expired.size());
    } else if (!in_flight.empty()) {
      // release one whose rows are all handed out (or that expired): what the batcher does once answered
      for (auto it = in_flight.begin(); it != in_flight.end(); ++it)
        if (!queued.contains(*it)) {
          s.Release(*it);
          ++releases;
          in_flight.erase(it);
          break;
        }
    }
    ASSERT_EQ(s.queued(), static_cast<int>(queued.size())) << "at step " << step;
  }
  // the run went through every path that changes the count
  EXPECT_GT(preemptions, 0);
  EXPECT_GT(expiries, 0);
  EXPECT_GT(rejections, 0);
  EXPECT_GT(releases, 100);
}

}  // namespace
}  // namespace evb::server
