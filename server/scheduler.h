#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace evb::server {

/// Request priority classes (reward_request.priority; docs/server.md "Scheduling"). Higher is
/// served first; a waiting lower class is never starved (SchedulerConfig::starvation_batches).
enum class Priority : int8_t { kBulk = 0, kEvaluation = 1, kInteractive = 2 };
inline constexpr int kPriorities = 3;

/// Fair scheduling and admission of admitted requests (documented defaults, docs/server.md).
struct SchedulerConfig {
  /// Global admission bounds: requests admitted and not yet answered, and their rows.
  int max_in_flight = 256;
  int64_t max_rows = int64_t{1} << 20;
  /// Per-tenant bounds (a tenant is a client id, or the group it names): one more is refused.
  int tenant_max_in_flight = 64;
  int64_t tenant_max_rows = int64_t{1} << 18;
  /// Rows a tenant's turn adds to a batch at most (the granularity of the fair queuing).
  int64_t quantum_rows = 256;
  /// A non-empty lower class waits at most this many batches of higher classes in a row.
  int starvation_batches = 8;
  /// Anticipation, microseconds (0: work-conserving). A pipelining tenant (a request admitted
  /// while another of its was in flight) whose queue ran empty while it is behind in virtual time
  /// is waited for: no tenant ahead of it is served for up to this long after its last arrival
  /// (while its arrivals come at most this far apart on average), so its next request, on its
  /// way, takes its turn instead of the cores going to the others. docs/server.md "Anticipation".
  int64_t anticipation_us = 1000;
};

/// What Admit decided: admitted or not, and which queued jobs of tenants over their share were
/// preempted to make room (already out of the scheduler: the caller answers them
/// REJECTED_OVERLOADED; Release of them is a no-op).
struct Admission {
  bool admitted = false;
  /// Why not, for the reply's error text.
  std::string reason;
  std::vector<uint64_t> preempted;
};

/// Rows [begin, end) of one job, scored as part of a batch.
struct Slice {
  uint64_t job = 0;
  int64_t begin = 0;
  int64_t end = 0;
};

/// One batch: slices of jobs of one model, at most the model's slice rows in all, and the jobs
/// whose deadline passed before their turn (answered without being scored).
struct ScheduledBatch {
  const void* model = nullptr;
  std::vector<Slice> slices;
  std::vector<uint64_t> expired;
  /// When the batch was cut short (or left empty) to wait for a pipelining tenant behind the
  /// others (SchedulerConfig::anticipation_us): the time to look again at the latest, unless a
  /// request arrives first. max(): nothing is held back.
  std::chrono::steady_clock::time_point hold_until = std::chrono::steady_clock::time_point::max();
  int64_t rows() const;
};

/// Per-tenant accounting since start, for the status message.
struct TenantCounters {
  int64_t requests = 0;  ///< admitted
  int64_t rows = 0;      ///< rows handed to batches
  int64_t rejected = 0;  ///< refused at admission or preempted
  int64_t expired = 0;   ///< deadline passed before scoring
  int in_flight = 0;
  int64_t in_flight_rows = 0;
};

/// Per-client queues served by start-time fair queuing on rows, with priorities, deadlines and
/// per-tenant admission. Jobs are opaque ids with a tenant, a model identity, a row count, a
/// priority and a deadline; the scheduler hands out row slices of them, so a large request is
/// scored in slices between other tenants' work (rows are scored independently, so slicing
/// changes no bit of a reply: tests/core/row_independence_test.cc).
///
/// Batches: the next class is the highest with queued work, unless a lower non-empty class has
/// waited starvation_batches batches. Within a class every tenant with queued work has a virtual
/// time: the rows it was served since it became active, counted from the class's virtual clock
/// at that moment. A batch takes the tenant whose turn, up to quantum_rows of its head job's
/// rows, would end at the least virtual time (WFQ's finish tag), then again, until it holds the
/// model's slice rows; only the model of
/// the first tenant's head job goes into one batch. Backlogged tenants so get equal rows whatever
/// their request sizes; a tenant that uses less than its share (a small window, one request at
/// a time) is behind the others whenever it sends, so it goes first in the next batch; and a
/// tenant coming back from idle starts at the clock, with no credit for the time it was idle, so
/// it cannot take more than the others by sending in bursts.
///
/// Anticipation: fair queuing orders what is queued, and a tenant with many small requests in
/// flight has most of them on their way (in its process, the network, the receive thread), not
/// queued, whenever the cores are busy with the others' large slices. A pipelining tenant behind
/// the others whose queue runs empty is so waited for, a bounded time after each arrival, before
/// a tenant ahead of it in virtual time is served: the cores it would have taken go to its
/// requests' way here, and backlogged tenants get equal rows also when one of them is limited by
/// its per-request costs. A tenant with one request at a time is never waited for (it is
/// latency-bound: it goes first whenever it sends, as above), and only a backlogged tenant's turn
/// waits (more than a quantum queued): a turn that empties its tenant's queue is served at once.
///
/// Admission: a tenant over its own bounds is refused. When the global bounds are full, a tenant
/// within its fair share (the global bounds divided by the tenants with work in flight) is still
/// admitted, and the newest not-yet-started job of the tenant most over its share is preempted;
/// a tenant over its share is refused.
///
/// Not thread-safe: the owner (Batcher) serialises every call.
class Scheduler {
 public:
  using Clock = std::chrono::steady_clock;
  /// The compute bound of a batch of a model, in rows (>= 1).
  using SliceRows = std::function<int64_t(const void* model)>;

  struct JobSpec {
    uint64_t id = 0;
    std::string tenant;
    const void* model = nullptr;
    int64_t rows = 0;
    Priority priority = Priority::kBulk;
    /// Clock::time_point::max() for none.
    Clock::time_point deadline = Clock::time_point::max();
    /// When it was received (anticipation's clock); unset: never waited for.
    Clock::time_point arrival{};
  };

  explicit Scheduler(SchedulerConfig config);
  // the active and absent lists point into tenant_queues_: a copy would point into the original;
  // a move keeps the map's nodes, so it keeps them valid
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;
  Scheduler(Scheduler&&) = default;
  Scheduler& operator=(Scheduler&&) = default;

  /// Admits (queues) the job or refuses it; ids must be unique among jobs not yet released.
  Admission Admit(const JobSpec& job);
  /// Removes expired jobs and forms the next batch; empty (no slices, maybe expired jobs) when
  /// nothing is queued.
  ScheduledBatch Next(Clock::time_point now, const SliceRows& slice_rows);
  /// The express turn: the next turns of the fair queue, taken while each is a whole job not
  /// started yet of at most max_job_rows rows (all of one model, up to max_rows rows in all);
  /// empty when the next turn is anything else (a large job, a started one). It serves turns in
  /// the queue's own order and charges them as Next does, only sooner, so it changes no tenant's
  /// share; it neither expires jobs (Next does) nor takes one whose deadline has passed.
  ScheduledBatch NextExpress(Clock::time_point now, int64_t max_job_rows, int64_t max_rows);
  /// The job is answered (its last slice scored, or rejected, or expired): its rows and request
  /// leave the admission bounds. Unknown ids are ignored.
  void Release(uint64_t job);

  /// Jobs with rows not yet handed to a batch (a count kept as jobs enter and leave the
  /// queues: the batcher asks several times a request, under its lock, and a server keeps the
  /// queues of up to kMaxTenantsKept clients it has seen).
  int queued() const { return queued_; }
  /// Jobs admitted and not yet released.
  int in_flight() const { return in_flight_; }
  int64_t in_flight_rows() const { return in_flight_rows_; }
  /// Every tenant seen so far, by name.
  const std::map<std::string, TenantCounters>& tenants() const { return counters_; }
  const SchedulerConfig& config() const { return config_; }

 private:
  struct Job {
    JobSpec spec;
    int64_t next_row = 0;  // rows before it were handed out
  };
  struct Tenant {
    std::string name;
    std::deque<uint64_t> queue;  // jobs with rows left, oldest first
    int64_t vtime = 0;           // virtual time: rows served since activation, from the clock then
    uint64_t since = 0;          // activation order (ties of virtual time)
    bool active = false;         // has queued jobs: in its class's active list
    // anticipation: arrivals, their mean gap, and whether it pipelines (a request admitted while
    // another of it was in flight, within kPipelineMemory); absent: in its class's absent list
    Clock::time_point last_arrival{};
    double gap_us = 0;
    Clock::time_point pipelined_until{};
    bool absent = false;
  };
  struct TenantKey {
    std::string name;
    int priority;
    bool operator<(const TenantKey& o) const { return priority != o.priority ? priority < o.priority : name < o.name; }
  };

  Tenant& TenantOf(const std::string& name, int priority);
  int ActiveTenants(const std::string& newcomer) const;
  void Expire(Clock::time_point now, ScheduledBatch* batch);
  /// The class the next batch comes from (-1: nothing queued); PickClass also counts the waits.
  int PeekClass() const;
  int PickClass();
  /// The active tenant of the class whose next turn ends at the least virtual time, among those
  /// whose head job is of `model` (any model when null); null when there is none.
  Tenant* NextTurn(int cls, const void* model) const;
  /// Hands rows [next_row, next_row + n) of the tenant's head job to the batch and charges them.
  void Serve(Tenant* t, int cls, int64_t n, ScheduledBatch* batch);
  void FillFromClass(int cls, const SliceRows& slice_rows, ScheduledBatch* batch);
  void Deactivate(Tenant* t, int cls);
  void Drop(uint64_t id);
  /// Anticipation: whether a turn of `t` (class cls) waits for an absent pipelining tenant
  /// behind it; then *until is lowered to when that wait ends. Drops absent tenants whose wait
  /// is over.
  bool HeldBack(const Tenant* t, int cls, Clock::time_point* until);

  SchedulerConfig config_;
  std::map<uint64_t, Job> jobs_;
  std::map<TenantKey, Tenant> tenant_queues_;
  std::vector<Tenant*> active_[kPriorities];  // tenants with queued jobs, per class
  std::vector<Tenant*> absent_[kPriorities];  // pipelining tenants whose queue ran empty, per class
  Clock::time_point now_{};                   // of the Next or NextExpress call running
  int64_t vclock_[kPriorities] = {};          // virtual time of the last tenant served
  uint64_t activations_ = 0;
  int waited_[kPriorities] = {};
  std::map<std::string, TenantCounters> counters_;
  int in_flight_ = 0;
  int64_t in_flight_rows_ = 0;
  int queued_ = 0;  // the jobs in the tenants' queues
};

}  // namespace evb::server
