#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/model.h"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "server/concurrency_meter.h"
#include "server/scheduler.h"

namespace evb::server {

/// The most work, at a model's measured rate, the receive thread scores itself (inline_rows):
/// what a request arriving meanwhile waits, in the socket, for it. (The rate is the machine's,
/// all cores; the receive thread scores on one, so the wait is up to the cores times this.)
inline constexpr double kInlineMaxUs = 100;

/// How admitted requests become Score calls (documented defaults, docs/server.md "Scheduling").
struct BatchingConfig {
  /// Rows one Score call may take at most.
  int max_batch_rows = 8192;
  /// The compute bound of a batch: rows = the model's measured rows/s x this, within
  /// [kMinSliceRows, max_batch_rows]; a larger request is scored in slices between other
  /// clients' work. 0: no time bound (max_batch_rows only).
  double max_batch_ms = 2.0;
  /// How long the oldest queued request may wait for others to join its batch. 0: a batch is
  /// whatever is queued when a worker is free (coalescing happens only under load).
  int max_queue_delay_us = 0;
  /// Threads forming and scoring batches (each Score call is itself parallel on TBB).
  int workers = 2;
  /// The express lane: a thread of its own that scores the fair queue's next turns while each
  /// is a whole request of at most this many rows (kSmallHeadRows in one Score call), so a
  /// light client's request does not wait for a worker busy with a 2 ms batch. 0: no express
  /// lane; none either with a positive max_queue_delay_us (requests asked to wait for company).
  int express_rows = 16;
  /// Scoring on the receive thread: when nothing is queued but the requests one read of the
  /// socket brought, the receive thread scores the fair queue's next turns itself while they are
  /// whole requests of one model, up to this many rows in all (at most kInlineMaxUs of work at
  /// the model's measured rate), and replies; the rest go to the batch workers and the express
  /// lane (Flush). No hand-over for a request an idle server can answer at once: one wake-up a
  /// request fewer. 0: never; none either with a positive max_queue_delay_us.
  int inline_rows = 64;
  /// The bound on that work in microseconds at the model's measured rate (kInlineMaxUs; a test
  /// on a slow, loaded build raises it so that the decision does not rest on the rate measured).
  double inline_max_us = kInlineMaxUs;
  /// Nice levels (0-19) added to the threads that score batches: the batch workers and the TBB
  /// workers that help them (server/thread_priority.h). The receive, reply, status and express
  /// threads keep the server's priority, so a request's wake-ups, and whatever else runs on the
  /// host (co-located rollout workers), take a core from scoring at once. 0: all at one priority.
  int scoring_nice = 0;
  /// Per-client queues, fairness, priorities and admission.
  SchedulerConfig scheduling;
};

/// Rows of a batch before the model's rate is measured, and the least a time bound can give.
inline constexpr int64_t kMinSliceRows = 64;
inline constexpr int64_t kFirstSliceRows = 1024;
/// A request of at most this many rows, whole in a batch beside larger work, is scored first in
/// a Score call of its own (up to kSmallHeadRows rows of such requests, the smallest first) and
/// answered before the batch's larger requests are scored: a 1-row request does not wait for
/// 2 ms of other clients' rows.
inline constexpr int64_t kSmallRequestRows = 64;
inline constexpr int64_t kSmallHeadRows = 128;
/// The batcher: admitted requests go to the Scheduler (per-client fair queuing on rows,
/// priorities, deadlines, per-client admission); worker threads take its batches (row slices of
/// requests of one model), score each with one Score call, and hand each request's reply to the
/// sink when its last slice is scored. A request whose deadline passed before its turn is
/// answered STATUS_DEADLINE_EXCEEDED unscored; a queued request preempted for a client within its
/// share is answered STATUS_REJECTED_OVERLOADED. Rows are scored independently, so slicing and
/// batching change no bit of a reply.
///
/// Threading: Submit and the accessors from any thread; Start and Stop from the owner. The sink
/// runs on a worker thread, or on Submit's thread for the replies Submit itself causes.
class Batcher {
 public:
  using Clock = std::chrono::steady_clock;
  /// One request to admit and the model version it was validated against.
  struct Item {
    evblcm::reward_request request;
    std::shared_ptr<const RewardModel> model;
    /// When the dispatch thread read it: scheduling (anticipation, --batch-delay-us) counts from here.
    Clock::time_point received;
    /// How long it lay in the server's socket before that read (the kernel's receipt timestamp to
    /// the read; zero where unknown): part of its queue time (the reply's queue_us) and latency.
    Clock::duration socket_wait{};
    /// Its arrival in the socket: where its queue time and latency count from.
    Clock::time_point arrived() const { return received - socket_wait; }
    /// Whose share it counts against: the group it names, else its client id (empty: client id).
    std::string tenant;
    Priority priority = Priority::kBulk;
    /// Not scored after this; max() for none.
    Clock::time_point deadline = Clock::time_point::max();
  };
  /// Called once per request, with queue_us and compute_us filled in and the rows of the largest
  /// batch its rows were in (0 when it was not scored). Must not throw.
  using ReplySink = std::function<void(evblcm::reward_reply& reply, const Item& item, int batch_rows)>;

  Batcher(BatchingConfig config, ReplySink sink);
  ~Batcher();
  Batcher(const Batcher&) = delete;
  Batcher& operator=(const Batcher&) = delete;

  void Start();
  /// When an admitted request's scorer is woken: at once (a batch worker or the express lane), or
  /// at the submitting thread's next Flush.
  enum class Wake { kNow, kAtFlush };
  /// Admits (queues) the request, or refuses it: then it is answered REJECTED_OVERLOADED with
  /// the reason through the sink before Submit returns, as are the queued requests it preempts.
  /// A request of no rows is answered at once. Every request gets exactly one sink call; Submit
  /// never blocks on scoring. With Wake::kAtFlush the caller must call Flush after it (one thread
  /// submits so: the receive thread, which calls Flush once the socket is drained).
  Admission Submit(Item item, Wake wake = Wake::kNow);
  /// After Submits with Wake::kAtFlush: scores them on this thread when they are all that is
  /// queued and small enough (BatchingConfig::inline_rows), else wakes the scorers Submit would
  /// have woken. Returns the requests scored here.
  int Flush();
  /// Scores everything still queued, then joins the workers.
  void Stop();
  /// Requests with rows not yet taken by a worker.
  int depth() const;
  /// Requests admitted and not yet answered, and their rows.
  int in_flight() const;
  int64_t in_flight_rows() const;
  /// Batches scored so far, and of them the express lane's and the receive thread's (Flush).
  int64_t batches() const;
  int64_t express_batches() const;
  int64_t inline_batches() const;
  /// Requests answered STATUS_DEADLINE_EXCEEDED, and preempted, so far.
  int64_t expired() const;
  int64_t preempted() const;
  /// Per-client accounting (the scheduler's).
  std::map<std::string, TenantCounters> tenants() const;

 private:
  struct Job {
    Item item;
    evblcm::reward_reply reply;  // status OK, omega and reward sized to the request's rows
    int64_t rows_done = 0;
    bool started = false;
    Clock::time_point start;
    double compute_us = 0;
    int batch_rows = 0;
    std::string failure;  // a slice's scoring failed: answered INTERNAL_ERROR once all are done
  };

  void WorkerLoop();
  /// The express lane's thread: waits for a small request, then scores the queue's next turns
  /// while they are small requests (Scheduler::NextExpress).
  void ExpressLoop();
  /// Marks the batch's jobs started and counts its expired jobs (under the lock).
  void Started(const ScheduledBatch& batch, std::shared_ptr<const RewardModel>* model);
  /// Answers the batch's expired jobs STATUS_DEADLINE_EXCEEDED (outside the lock).
  void AnswerExpired(const ScheduledBatch& batch);
  /// Scores one batch's slices into their jobs' replies (outside the lock).
  void Score(const ScheduledBatch& batch, const RewardModel& model);
  /// The batch's whole small requests (kSmallRequestRows, smallest first, up to kSmallHeadRows) into
  /// small and the other slices into rest; small stays empty unless both parts have slices.
  void SplitSmallRequests(const ScheduledBatch& batch, ScheduledBatch* small, ScheduledBatch* rest);
  /// Scores batch, adds its time (plus waited_us, a head scored before it) to its jobs' compute,
  /// answers the jobs whose last slice it held; measure_rate: the time updates the model's rate.
  /// Returns the Score call's microseconds.
  double ScoreAndAnswer(const ScheduledBatch& batch, const RewardModel& model, double waited_us,
                        bool measure_rate);
  /// Under the lock: the rows of a batch of this model (its compute bound).
  int64_t SliceRows(const RewardModel* model) const;
  /// Under the lock: the oldest queued request not started yet (max() if none) and the rows of
  /// the requests not started.
  Clock::time_point OldestWaiting(int64_t* waiting_rows) const;
  void Answer(uint64_t id, int8_t status, const std::string& error);

  BatchingConfig config_;
  ReplySink sink_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::condition_variable express_cv_;
  bool express_wake_ = false;  // a small request was admitted since the express lane last looked
  bool express_on_ = false;    // the express lane runs (set by Start before any Submit)
  bool inline_on_ = false;     // Flush may score (set by Start)
  // admitted with Wake::kAtFlush since the last Flush: ids, and whether one was for the express
  // lane and one for the workers
  std::vector<uint64_t> at_flush_;
  bool at_flush_express_ = false, at_flush_workers_ = false;
  Scheduler scheduler_;
  std::map<uint64_t, Job> jobs_;
  uint64_t next_id_ = 1;
  std::map<const RewardModel*, double> rows_per_us_;  // measured (the machine's), smoothed
  ConcurrencyMeter scoring_;  // the Score calls running, for a shared call's rate
  bool stopping_ = false;
  int64_t batches_ = 0, express_batches_ = 0, inline_batches_ = 0, expired_ = 0, preempted_ = 0;
  std::vector<std::thread> workers_;
  std::thread express_;
};

}  // namespace evb::server
