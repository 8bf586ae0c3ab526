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
  /// Deficit round robin quantum: rows a tenant may add to batches per round.
  int64_t quantum_rows = 256;
  /// A non-empty lower class waits at most this many batches of higher classes in a row.
  int starvation_batches = 8;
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

/// Per-client queues served by deficit round robin on rows, with priorities, deadlines and
/// per-tenant admission. Jobs are opaque ids with a tenant, a model identity, a row count, a
/// priority and a deadline; the scheduler hands out row slices of them, so a large request is
/// scored in slices between other tenants' work (rows are scored independently, so slicing
/// changes no bit of a reply: tests/core/row_independence_test.cc).
///
/// Batches: the next class is the highest with queued work, unless a lower non-empty class has
/// waited starvation_batches batches; within a class, tenants in rotation each add up to their
/// deficit (quantum_rows per visit) of their oldest jobs' rows until the batch holds the model's
/// slice rows; only the model of the first served tenant's head job is taken into one batch.
/// A tenant that had nothing queued and gets a job is served before the rotation, up to one
/// quantum, then joins the rotation's tail if it still has rows (the sparse-flow rule of
/// FQ-CoDel): a client with a small window, whose queue empties at each turn, waits for the next
/// batch rather than a whole round, and can never take more than a quantum per time it comes
/// back from idle.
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
  };

  explicit Scheduler(SchedulerConfig config);

  /// Admits (queues) the job or refuses it; ids must be unique among jobs not yet released.
  Admission Admit(const JobSpec& job);
  /// Removes expired jobs and forms the next batch; empty (no slices, maybe expired jobs) when
  /// nothing is queued.
  ScheduledBatch Next(Clock::time_point now, const SliceRows& slice_rows);
  /// The job is answered (its last slice scored, or rejected, or expired): its rows and request
  /// leave the admission bounds. Unknown ids are ignored.
  void Release(uint64_t job);

  /// Jobs with rows not yet handed to a batch.
  int queued() const;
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
    int64_t deficit = 0;
    bool active = false;         // in its class's fresh list or rotation (maybe emptied, until the rotation meets it)
  };
  struct TenantKey {
    std::string name;
    int priority;
    bool operator<(const TenantKey& o) const { return priority != o.priority ? priority < o.priority : name < o.name; }
  };

  Tenant& TenantOf(const std::string& name, int priority);
  int ActiveTenants(const std::string& newcomer) const;
  void Expire(Clock::time_point now, ScheduledBatch* batch);
  int PickClass();
  void FillFromClass(int cls, const SliceRows& slice_rows, ScheduledBatch* batch);
  /// One visit of a tenant while a batch is formed: kEmptied (nothing left; the caller keeps it
  /// in the rotation once, or deactivates it),
  /// kCutShort (the batch filled before its deficit ran out), kOtherModel (its head job is of
  /// another model: untouched), kServed (its deficit is used up, rows remain).
  enum class Visit { kEmptied, kCutShort, kOtherModel, kServed };
  Visit Serve(Tenant* t, const SliceRows& slice_rows, int64_t* limit, int64_t* taken, ScheduledBatch* batch);
  void Drop(uint64_t id);

  SchedulerConfig config_;
  std::map<uint64_t, Job> jobs_;
  std::map<TenantKey, Tenant> tenant_queues_;
  std::deque<Tenant*> rotation_[kPriorities];
  std::deque<Tenant*> fresh_[kPriorities];  // active since they last had nothing queued, not yet served
  int waited_[kPriorities] = {};
  std::map<std::string, TenantCounters> counters_;
  int in_flight_ = 0;
  int64_t in_flight_rows_ = 0;
};

}  // namespace evb::server
