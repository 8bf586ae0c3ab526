#include "server/scheduler.h"

#include <algorithm>
#include <sstream>

#include "core/base/check.h"

namespace evb::server {

namespace {

// tenants kept in the counters table; idle ones beyond it are forgotten (a restarted client
// comes back under a new id, so the table would otherwise grow without bound)
constexpr size_t kMaxTenantsKept = 1024;
// anticipation: how long a request admitted beside another of its tenant marks it pipelining,
// and the weight of the newest gap in its mean gap between arrivals
constexpr auto kPipelineMemory = std::chrono::milliseconds(100);
constexpr double kGapSmoothing = 0.125;

}  // namespace

int64_t ScheduledBatch::rows() const {
  int64_t n = 0;
  for (const Slice& s : slices) n += s.end - s.begin;
  return n;
}

Scheduler::Scheduler(SchedulerConfig config) : config_(config) {
  EVB_THROW_UNLESS(config_.max_in_flight > 0, "--max-in-flight must be positive, got " << config_.max_in_flight);
  EVB_THROW_UNLESS(config_.max_rows > 0, "--max-queued-rows must be positive, got " << config_.max_rows);
  EVB_THROW_UNLESS(config_.tenant_max_in_flight > 0,
                   "--client-max-in-flight must be positive, got " << config_.tenant_max_in_flight);
  EVB_THROW_UNLESS(config_.tenant_max_rows > 0, "--client-max-rows must be positive, got " << config_.tenant_max_rows);
  EVB_THROW_UNLESS(config_.quantum_rows > 0, "--quantum-rows must be positive, got " << config_.quantum_rows);
  EVB_THROW_UNLESS(config_.starvation_batches >= 1,
                   "--starvation-batches must be >= 1, got " << config_.starvation_batches);
  EVB_THROW_UNLESS(config_.anticipation_us >= 0 && config_.anticipation_us <= 1000000,
                   "--anticipation-us must be in [0, 1000000] (0: work-conserving), got " << config_.anticipation_us);
}

Scheduler::Tenant& Scheduler::TenantOf(const std::string& name, int priority) {
  Tenant& t = tenant_queues_[TenantKey{name, priority}];
  if (t.name.empty()) t.name = name;
  return t;
}

int Scheduler::ActiveTenants(const std::string& newcomer) const {
  int n = 0;
  bool counted_newcomer = false;
  for (const auto& [name, c] : counters_) {
    if (c.in_flight > 0) {
      ++n;
      if (name == newcomer) counted_newcomer = true;
    }
  }
  return n + (counted_newcomer ? 0 : 1);
}

Admission Scheduler::Admit(const JobSpec& job) {
  EVB_DEMAND(job.rows > 0 && !jobs_.contains(job.id));
  const int cls = static_cast<int>(job.priority);
  EVB_DEMAND(cls >= 0 && cls < kPriorities);
  Admission a;
  TenantCounters& c = counters_[job.tenant];

  // the tenant's own bounds
  if (c.in_flight + 1 > config_.tenant_max_in_flight || c.in_flight_rows + job.rows > config_.tenant_max_rows) {
    ++c.rejected;
    std::ostringstream why;
    why << "client '" << job.tenant << "' has " << c.in_flight << " requests (" << c.in_flight_rows
        << " rows) in flight; its bound is " << config_.tenant_max_in_flight << " requests and "
        << config_.tenant_max_rows << " rows: retry after a reply";
    a.reason = why.str();
    return a;
  }

  // the global bounds: full means over-share tenants lose first
  const bool full = in_flight_ + 1 > config_.max_in_flight || in_flight_rows_ + job.rows > config_.max_rows;
  if (full) {
    // the share counts this tenant as active even if it has nothing in flight yet
    const auto n = static_cast<int64_t>(ActiveTenants(job.tenant));
    const int64_t share_jobs = std::max<int64_t>(1, config_.max_in_flight / n);
    const int64_t share_rows = std::max<int64_t>(1, config_.max_rows / n);
    const auto over = [&](const TenantCounters& t, int64_t rows, int jobs) {
      return t.in_flight + jobs > share_jobs || t.in_flight_rows + rows > share_rows;
    };
    if (over(c, job.rows, 1)) {
      ++c.rejected;
      std::ostringstream why;
      why << "server at its admission bound and client '" << job.tenant << "' over its fair share ("
          << c.in_flight << " requests, " << c.in_flight_rows << " rows in flight; share " << share_jobs
          << " requests, " << share_rows << " rows)";
      a.reason = why.str();
      return a;
    }
    // preempt the newest not-yet-started jobs of the tenants most over their share
    while (in_flight_ + 1 > config_.max_in_flight || in_flight_rows_ + job.rows > config_.max_rows) {
      const std::string* worst = nullptr;
      double worst_excess = 1.0;
      for (const auto& [name, t] : counters_) {
        if (!over(t, 0, 0) || name == job.tenant) continue;
        const double excess = std::max(static_cast<double>(t.in_flight) / static_cast<double>(share_jobs),
                                       static_cast<double>(t.in_flight_rows) / static_cast<double>(share_rows));
        if (excess <= worst_excess) continue;
        // it needs a job not started yet
        bool has = false;
        for (int p = 0; p < kPriorities && !has; ++p) {
          auto it = tenant_queues_.find(TenantKey{name, p});
          if (it == tenant_queues_.end()) continue;
          for (uint64_t id : it->second.queue)
            if (jobs_.at(id).next_row == 0) has = true;
        }
        if (has) {
          worst = &name;
          worst_excess = excess;
        }
      }
      if (worst == nullptr) break;  // nothing preemptable: a within-share tenant is admitted anyway
      // its newest unstarted job, lowest priority first
      uint64_t victim = 0;
      bool found = false;
      for (int p = 0; p < kPriorities && !found; ++p) {
        auto it = tenant_queues_.find(TenantKey{*worst, p});
        if (it == tenant_queues_.end()) continue;
        for (auto q = it->second.queue.rbegin(); q != it->second.queue.rend(); ++q) {
          if (jobs_.at(*q).next_row == 0) {
            victim = *q;
            found = true;
            break;
          }
        }
      }
      EVB_DEMAND(found);
      ++counters_[*worst].rejected;
      Drop(victim);
      a.preempted.push_back(victim);
      // a preempted job still counts until its owner releases it; count the room it frees here
      const Job& v = jobs_.at(victim);
      in_flight_ -= 1;
      in_flight_rows_ -= v.spec.rows;
      TenantCounters& vc = counters_[v.spec.tenant];
      vc.in_flight -= 1;
      vc.in_flight_rows -= v.spec.rows;
      jobs_.erase(victim);
    }
  }

  // queue it
  jobs_.emplace(job.id, Job{job});
  Tenant& t = TenantOf(job.tenant, cls);
  if (job.arrival != Clock::time_point{}) {
    // anticipation's view of the tenant: its arrivals, and whether it pipelines
    if (t.last_arrival != Clock::time_point{}) {
      const double gap = std::chrono::duration<double, std::micro>(job.arrival - t.last_arrival).count();
      t.gap_us += kGapSmoothing * (std::max(0.0, gap) - t.gap_us);
    }
    t.last_arrival = std::max(t.last_arrival, job.arrival);
    if (c.in_flight > 0) t.pipelined_until = job.arrival + kPipelineMemory;
  }
  const bool waited_for = t.absent;
  if (t.absent) {  // what it was waited for
    t.absent = false;
    auto& list = absent_[cls];
    list.erase(std::remove(list.begin(), list.end(), &t), list.end());
  }
  t.queue.push_back(job.id);
  ++queued_;
  if (!t.active) {
    // a tenant with nothing queued becomes active at the class's virtual clock: it has no
    // credit for its idle time, and no debt either; except one that was waited for: it was not
    // idle but on its way, and keeps its place (at most a quantum behind the clock: nobody
    // further ahead of it was served meanwhile)
    t.active = true;
    if (!waited_for) t.vtime = std::max(t.vtime, vclock_[cls]);
    t.since = ++activations_;
    active_[cls].push_back(&t);
  }
  ++c.requests;
  ++c.in_flight;
  c.in_flight_rows += job.rows;
  ++in_flight_;
  in_flight_rows_ += job.rows;
  a.admitted = true;
  return a;
}

void Scheduler::Drop(uint64_t id) {
  auto j = jobs_.find(id);
  if (j == jobs_.end()) return;
  const int cls = static_cast<int>(j->second.spec.priority);
  auto it = tenant_queues_.find(TenantKey{j->second.spec.tenant, cls});
  if (it == tenant_queues_.end()) return;
  Tenant& t = it->second;
  auto q = std::find(t.queue.begin(), t.queue.end(), id);
  if (q == t.queue.end()) return;
  t.queue.erase(q);
  --queued_;
  if (t.queue.empty() && t.active) Deactivate(&t, cls);
}

void Scheduler::Deactivate(Tenant* t, int cls) {
  t->active = false;
  auto& list = active_[cls];
  list.erase(std::remove(list.begin(), list.end(), t), list.end());
  // a pipelining tenant arriving often enough: its next request is likely on its way
  const auto window = std::chrono::microseconds(config_.anticipation_us);
  if (config_.anticipation_us > 0 && !t->absent && t->pipelined_until > now_ && now_ < t->last_arrival + window &&
      t->gap_us <= static_cast<double>(config_.anticipation_us)) {
    t->absent = true;
    absent_[cls].push_back(t);
  }
}

bool Scheduler::HeldBack(const Tenant* t, int cls, Clock::time_point* until) {
  if (config_.anticipation_us <= 0) return false;
  // only a backlogged tenant's turn waits: one whose queue is more than this turn. A tenant with
  // at most a quantum queued is served whole, in less time than the wait would cost it, and is
  // not taking a pipelining tenant's share by it (without this, eight clients of one 64-row
  // request at a time, about a millisecond apart, at half the saturating load: queue p99 2.0 ms
  // against 0.15 with no anticipation, bench/analysis.md)
  int64_t queued = 0;
  for (uint64_t id : t->queue) {
    const Job& j = jobs_.at(id);
    queued += j.spec.rows - j.next_row;
    if (queued > config_.quantum_rows) break;
  }
  if (queued <= config_.quantum_rows) return false;
  const auto window = std::chrono::microseconds(config_.anticipation_us);
  bool held = false;
  auto& list = absent_[cls];
  for (size_t i = 0; i < list.size();) {
    Tenant* a = list[i];
    const auto ends = a->last_arrival + window;
    if (now_ >= ends || now_ >= a->pipelined_until) {  // waited long enough: it is idle
      a->absent = false;
      list[i] = list.back();
      list.pop_back();
      continue;
    }
    // behind where the turn would start: its request would go first if it were here (a slack
    // of a quantum here let the large clients lead by one per arrival of the small one: Jain
    // 0.947 against 0.990 without, bench/analysis.md)
    if (a->vtime < t->vtime) {
      held = true;
      *until = std::min(*until, ends);
    }
    ++i;
  }
  return held;
}

void Scheduler::Expire(Clock::time_point now, ScheduledBatch* batch) {
  // only jobs not started: once a slice is scored the rest is scored too
  // (a tenant with anything queued is active: the active lists, not every tenant kept)
  std::vector<uint64_t> expired;
  for (int c = 0; c < kPriorities; ++c)
    for (const Tenant* t : active_[c])
      for (uint64_t id : t->queue) {
        const Job& j = jobs_.at(id);
        if (j.next_row == 0 && j.spec.deadline < now) expired.push_back(id);
      }
  for (uint64_t id : expired) {
    ++counters_[jobs_.at(id).spec.tenant].expired;
    Drop(id);
    batch->expired.push_back(id);
  }
}

int Scheduler::PeekClass() const {
  const auto queued = [this](int c) { return !active_[c].empty(); };  // active: jobs queued
  int pick = -1;
  for (int c = kPriorities - 1; c >= 0; --c)
    if (queued(c)) {
      pick = c;
      break;
    }
  if (pick < 0) return -1;
  // a lower class that has waited long enough goes first (the highest such)
  for (int c = pick - 1; c >= 0; --c)
    if (queued(c) && waited_[c] >= config_.starvation_batches) return c;
  return pick;
}

int Scheduler::PickClass() {
  const int pick = PeekClass();
  if (pick < 0) return -1;
  for (int c = 0; c < kPriorities; ++c) waited_[c] = (c == pick || active_[c].empty()) ? 0 : waited_[c] + 1;
  return pick;
}

Scheduler::Tenant* Scheduler::NextTurn(int cls, const void* model) const {
  Tenant* best = nullptr;
  int64_t best_finish = 0;
  for (Tenant* t : active_[cls]) {
    const Job& head = jobs_.at(t->queue.front());
    if (model != nullptr && head.spec.model != model) continue;
    // the virtual time its turn would end at: of two tenants level in virtual time, the one
    // with the smaller turn (a few rows against a quantum) goes first
    const int64_t finish = t->vtime + std::min(head.spec.rows - head.next_row, config_.quantum_rows);
    if (best == nullptr || finish < best_finish || (finish == best_finish && t->since < best->since)) {
      best = t;
      best_finish = finish;
    }
  }
  return best;
}

void Scheduler::Serve(Tenant* t, int cls, int64_t n, ScheduledBatch* batch) {
  Job& j = jobs_.at(t->queue.front());
  if (!batch->slices.empty() && batch->slices.back().job == j.spec.id && batch->slices.back().end == j.next_row)
    batch->slices.back().end += n;  // the same job again: one contiguous slice
  else
    batch->slices.push_back(Slice{j.spec.id, j.next_row, j.next_row + n});
  j.next_row += n;
  counters_[t->name].rows += n;
  // the clock moves to the served tenant's virtual time before its rows
  vclock_[cls] = t->vtime;
  t->vtime += n;
  if (j.next_row == j.spec.rows) {
    t->queue.pop_front();
    --queued_;
  }
  if (t->queue.empty()) Deactivate(t, cls);
}

void Scheduler::FillFromClass(int cls, const SliceRows& slice_rows, ScheduledBatch* batch) {
  // fair queuing on rows: the next rows come from the active tenant whose turn (at most a
  // quantum of its head job) would end at the least virtual time (its virtual time: rows it was
  // served since it last became active, from the class's clock then; the earliest activated on a
  // tie) and whose head job is of the batch's model
  int64_t limit = 0, taken = 0;
  while (batch->model == nullptr || taken < limit) {
    Tenant* best = NextTurn(cls, batch->model);
    if (best == nullptr) return;  // nothing of this model left
    if (HeldBack(best, cls, &batch->hold_until)) return;  // a tenant behind it is on its way
    const Job& j = jobs_.at(best->queue.front());
    if (batch->model == nullptr) {
      batch->model = j.spec.model;
      limit = std::max<int64_t>(1, slice_rows(batch->model));
    }
    const int64_t n = std::min({j.spec.rows - j.next_row, config_.quantum_rows, limit - taken});
    Serve(best, cls, n, batch);
    taken += n;
  }
}

ScheduledBatch Scheduler::Next(Clock::time_point now, const SliceRows& slice_rows) {
  now_ = std::max(now_, now);
  ScheduledBatch batch;
  Expire(now, &batch);
  const int cls = PickClass();
  if (cls >= 0) FillFromClass(cls, slice_rows, &batch);
  return batch;
}

ScheduledBatch Scheduler::NextExpress(Clock::time_point now, int64_t max_job_rows, int64_t max_rows) {
  now_ = std::max(now_, now);
  ScheduledBatch batch;
  int64_t taken = 0;
  for (;;) {
    // the turn Next would serve first: of the class it would pick, the least finish tag of any model
    const int cls = PeekClass();
    if (cls < 0) break;
    Tenant* t = NextTurn(cls, nullptr);
    if (HeldBack(t, cls, &batch.hold_until)) break;  // as Next would hold it
    const Job& j = jobs_.at(t->queue.front());
    const bool small_whole = j.next_row == 0 && j.spec.rows <= max_job_rows && j.spec.deadline >= now;
    if (!small_whole || taken + j.spec.rows > max_rows) break;
    if (batch.model == nullptr) batch.model = j.spec.model;
    if (j.spec.model != batch.model) break;
    taken += j.spec.rows;
    Serve(t, cls, j.spec.rows, &batch);
  }
  return batch;
}

void Scheduler::Release(uint64_t id) {
  auto j = jobs_.find(id);
  if (j == jobs_.end()) return;
  Drop(id);
  const JobSpec& s = j->second.spec;
  TenantCounters& c = counters_[s.tenant];
  c.in_flight -= 1;
  c.in_flight_rows -= s.rows;
  in_flight_ -= 1;
  in_flight_rows_ -= s.rows;
  const std::string tenant = s.tenant;
  const int cls = static_cast<int>(s.priority);
  jobs_.erase(j);
  // forget idle queues the clock has caught up with (one ahead of the clock keeps what it was
  // served ahead, or coming back it would start level with the others), and idle tenants beyond
  // the table's size
  const auto forgettable = [this](const TenantKey& key, const Tenant& t) {
    return t.queue.empty() && !t.active && !t.absent && t.vtime <= vclock_[key.priority];
  };
  auto q = tenant_queues_.find(TenantKey{tenant, cls});
  if (q != tenant_queues_.end() && forgettable(q->first, q->second)) tenant_queues_.erase(q);
  if (tenant_queues_.size() > kMaxTenantsKept)
    for (auto it = tenant_queues_.begin(); it != tenant_queues_.end();)
      it = forgettable(it->first, it->second) ? tenant_queues_.erase(it) : std::next(it);
  if (counters_.size() > kMaxTenantsKept && c.in_flight == 0) counters_.erase(tenant);
}

}  // namespace evb::server
