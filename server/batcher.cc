#include "server/batcher.h"

#include <algorithm>
#include <cmath>

#include <tbb/task_arena.h>

#include "core/base/check.h"
#include "server/request_handler.h"
#include "server/thread_priority.h"

namespace evb::server {

namespace {

using Reply = evblcm::reward_reply;

int32_t Micros(Batcher::Clock::duration d) {
  return static_cast<int32_t>(std::chrono::duration_cast<std::chrono::microseconds>(d).count());
}

// weight of the newest measurement in a model's smoothed rate
constexpr double kRateSmoothing = 0.2;

}  // namespace

Batcher::Batcher(BatchingConfig config, ReplySink sink)
    : config_(config), sink_(std::move(sink)), scheduler_(config.scheduling) {
  EVB_THROW_UNLESS(config_.max_batch_rows > 0, "--batch-rows must be positive, got " << config_.max_batch_rows);
  EVB_THROW_UNLESS(config_.max_batch_ms >= 0 && std::isfinite(config_.max_batch_ms),
                   "--max-batch-ms must be >= 0 (0: no time bound), got " << config_.max_batch_ms);
  EVB_THROW_UNLESS(config_.max_queue_delay_us >= 0,
                   "--batch-delay-us must be >= 0, got " << config_.max_queue_delay_us);
  EVB_THROW_UNLESS(config_.workers > 0 && config_.workers <= 64,
                   "--batch-workers must be in [1, 64], got " << config_.workers);
  EVB_THROW_UNLESS(config_.scoring_nice >= 0 && config_.scoring_nice <= 19,
                   "--scoring-nice must be in [0, 19] (0: the server's own priority), got " << config_.scoring_nice);
  EVB_THROW_UNLESS(config_.express_rows >= 0 && config_.express_rows <= kSmallHeadRows,
                   "--express-rows must be in [0, " << kSmallHeadRows << "] (0: no express lane), got "
                                                    << config_.express_rows);
  EVB_THROW_UNLESS(config_.inline_rows >= 0 && config_.inline_rows <= kSmallHeadRows,
                   "--inline-rows must be in [0, " << kSmallHeadRows << "] (0: never on the receive thread), got "
                                                   << config_.inline_rows);
  EVB_THROW_UNLESS(config_.inline_max_us > 0,
                   "the inline work bound must be positive, got " << config_.inline_max_us);
}

Batcher::~Batcher() { Stop(); }

void Batcher::Start() {
  EVB_DEMAND(workers_.empty());
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = false;
    // a positive queue delay asks small requests to wait for company: no express lane then
    express_on_ = config_.express_rows > 0 && config_.max_queue_delay_us == 0;
    inline_on_ = config_.inline_rows > 0 && config_.max_queue_delay_us == 0;
  }
  for (int i = 0; i < config_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
  if (express_on_) express_ = std::thread([this] { ExpressLoop(); });
}

void Batcher::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  express_cv_.notify_all();
  if (express_.joinable()) express_.join();
  for (auto& t : workers_) t.join();
  workers_.clear();
}

int64_t Batcher::SliceRows(const RewardModel* model) const {
  const auto cap = static_cast<int64_t>(config_.max_batch_rows);
  if (config_.max_batch_ms <= 0) return cap;
  auto it = rows_per_us_.find(model);
  if (it == rows_per_us_.end()) return std::min(cap, kFirstSliceRows);
  const auto rows = static_cast<int64_t>(it->second * config_.max_batch_ms * 1000.0);
  return std::clamp(rows, std::min(cap, kMinSliceRows), cap);
}

Admission Batcher::Submit(Item item, Wake wake) {
  if (item.tenant.empty()) item.tenant = item.request.client_id;
  if (item.request.rows == 0) {  // nothing to score: answered at once
    Reply reply = ErrorReply(item.request, Reply::STATUS_OK, "");
    reply.rows = 0;
    sink_(reply, item, 0);
    Admission a;
    a.admitted = true;
    return a;
  }
  std::vector<Job> preempted;
  Admission a;
  bool wake_express = false;  // an admitted request the express lane may take
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Scheduler::JobSpec spec;
    spec.id = next_id_++;
    spec.tenant = item.tenant;
    spec.model = item.model.get();
    spec.rows = item.request.rows;
    spec.priority = item.priority;
    spec.deadline = item.deadline;
    spec.arrival = item.received;
    a = scheduler_.Admit(spec);
    for (uint64_t id : a.preempted) {
      auto j = jobs_.find(id);
      EVB_DEMAND(j != jobs_.end());
      preempted.push_back(std::move(j->second));
      jobs_.erase(j);
    }
    preempted_ += static_cast<int64_t>(preempted.size());
    if (a.admitted) {
      Job job;
      job.reply = ErrorReply(item.request, Reply::STATUS_OK, "");
      job.reply.rows = item.request.rows;
      job.reply.omega.resize(static_cast<size_t>(item.request.rows));
      job.reply.reward.resize(static_cast<size_t>(item.request.rows));
      job.item = std::move(item);
      jobs_.emplace(spec.id, std::move(job));
      wake_express = express_on_ && spec.rows <= config_.express_rows;
      if (wake == Wake::kAtFlush) {
        // the scorer is woken (or the request scored) by the caller's Flush
        at_flush_.push_back(spec.id);
        (wake_express ? at_flush_express_ : at_flush_workers_) = true;
      } else if (wake_express) {
        express_wake_ = true;
      }
    }
  }
  if (a.admitted && wake == Wake::kAtFlush) {
    // nothing to wake yet
  } else if (a.admitted) {
    // a request the express lane may take wakes only it (waking a worker too cost a futex wake-up
    // and a look at the queue per small request, for nothing when the express lane takes it); the
    // express lane wakes a worker when the queue's next turn is not one it takes
    if (wake_express)
      express_cv_.notify_one();
    else
      cv_.notify_one();
  } else {
    Reply r = ErrorReply(item.request, Reply::STATUS_REJECTED_OVERLOADED, a.reason + "; retry later");
    sink_(r, item, 0);
  }
  // the preempted: refused after all, in favour of a client within its share
  for (Job& j : preempted) {
    Reply r = ErrorReply(j.item.request, Reply::STATUS_REJECTED_OVERLOADED,
                         "preempted: server full and client '" + j.item.tenant +
                             "' over its fair share; a client within its share took the room; retry later");
    r.queue_us = Micros(Clock::now() - j.item.arrived());
    sink_(r, j.item, 0);
  }
  return a;
}

int Batcher::Flush() {
  ScheduledBatch batch;
  std::shared_ptr<const RewardModel> model;
  bool wake_express = false, wake_workers = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (at_flush_.empty()) return 0;
    // nothing queued but what this read brought (no one older is waiting), and its next turns
    // small, whole and of known cost: those turns scored here, in the fair queue's order
    // (NextExpress charges them as a worker would), the rest handed over
    bool here = inline_on_ && !stopping_ && static_cast<int>(at_flush_.size()) == scheduler_.queued();
    for (size_t k = 0; here && k < at_flush_.size(); ++k) {
      auto j = jobs_.find(at_flush_[k]);
      // (answered already, preempted by a later request of the same read; or taken by a scorer)
      if (j == jobs_.end() || j->second.started) {
        here = false;
      } else {
        const auto rate = rows_per_us_.find(j->second.item.model.get());
        here = rate != rows_per_us_.end() && config_.inline_rows <= rate->second * config_.inline_max_us;
      }
    }
    if (here) {
      batch = scheduler_.NextExpress(Clock::now(), config_.inline_rows, config_.inline_rows);
      if (!batch.slices.empty()) {
        Started(batch, &model);
        ++inline_batches_;
      }
    }
    // what is left (a larger turn, another model, a turn held back) to the scorers Submit would
    // have woken
    if (scheduler_.queued() > 0) {
      wake_express = at_flush_express_;
      wake_workers = at_flush_workers_ || !at_flush_express_;
      if (wake_express) express_wake_ = true;
    }
    at_flush_.clear();
    at_flush_express_ = at_flush_workers_ = false;
  }
  if (wake_express) express_cv_.notify_one();
  if (wake_workers) cv_.notify_one();
  if (batch.slices.empty()) return 0;
  ScoreAndAnswer(batch, *model, 0, /*measure_rate=*/false);
  return static_cast<int>(batch.slices.size());
}

Batcher::Clock::time_point Batcher::OldestWaiting(int64_t* waiting_rows) const {
  auto oldest = Clock::time_point::max();
  *waiting_rows = 0;
  for (const auto& [id, j] : jobs_)
    if (!j.started) {
      oldest = std::min(oldest, j.item.received);
      *waiting_rows += j.item.request.rows;
    }
  return oldest;
}

void Batcher::Answer(uint64_t id, int8_t status, const std::string& error) {
  Job job;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return;
    job = std::move(it->second);
    jobs_.erase(it);
    scheduler_.Release(id);
  }
  Reply r = ErrorReply(job.item.request, status, error);
  r.queue_us = Micros(Clock::now() - job.item.arrived());
  sink_(r, job.item, 0);
}

void Batcher::Score(const ScheduledBatch& batch, const RewardModel& model) {
  // the slices' rows, [obs, act], stacked in batch order
  const int obs_dim = model.info().obs_dim, act_dim = model.info().act_dim;
  RowMatrix rows(batch.rows(), obs_dim + act_dim);
  std::vector<Job*> owners;
  owners.reserve(batch.slices.size());
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const Slice& s : batch.slices) owners.push_back(&jobs_.at(s.job));
  }
  Eigen::Index at = 0;
  for (size_t k = 0; k < batch.slices.size(); ++k) {
    const Slice& s = batch.slices[k];
    const auto& r = owners[k]->item.request;
    const Eigen::Index n = s.end - s.begin;
    EVB_DEMAND(r.obs_dim == obs_dim && r.act_dim == act_dim);
    CopyRequestRows(r, s.begin, n, &rows, at);
    at += n;
  }
  Vector omega, reward;
  // isolated: while this call waits for its own parallel work, its thread takes no task of
  // another worker's batch (a small batch would otherwise finish only with a large one's chunk)
  tbb::this_task_arena::isolate([&] { model.Score(rows, &omega, &reward); });
  // each slice's scores into its reply, at its rows (slices of one job never overlap)
  at = 0;
  for (size_t k = 0; k < batch.slices.size(); ++k) {
    const Slice& s = batch.slices[k];
    const Eigen::Index n = s.end - s.begin;
    std::copy(omega.data() + at, omega.data() + at + n, owners[k]->reply.omega.begin() + s.begin);
    std::copy(reward.data() + at, reward.data() + at + n, owners[k]->reply.reward.begin() + s.begin);
    at += n;
  }
}

void Batcher::WorkerLoop() {
  NameThisThread("evb-batch");
  LowerThisServerThread(config_.scoring_nice, "a batch worker");
  const ScoringTbbWorkersObserver tbb_workers("evb-score", config_.scoring_nice);
  const auto slice_rows = [this](const void* m) { return SliceRows(static_cast<const RewardModel*>(m)); };
  for (;;) {
    ScheduledBatch batch;
    std::shared_ptr<const RewardModel> model;
    bool more = false;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      for (;;) {
        const auto now = Clock::now();
        // wait for company while the oldest waiting request is inside its delay (not when stopping)
        // (the rest of a request already started never waits; with only such rest queued there
        // is no oldest waiting request)
        if (!stopping_ && config_.max_queue_delay_us > 0 && scheduler_.queued() > 0) {
          int64_t waiting_rows = 0;
          const auto oldest = OldestWaiting(&waiting_rows);
          if (oldest != Clock::time_point::max()) {
            const auto due = oldest + std::chrono::microseconds(config_.max_queue_delay_us);
            if (now < due && waiting_rows < config_.max_batch_rows) {
              cv_.wait_until(lock, due);
              continue;
            }
          }
        }
        batch = scheduler_.Next(now, slice_rows);
        if (!batch.slices.empty() || !batch.expired.empty()) break;
        if (stopping_ && scheduler_.queued() == 0) return;
        // held back for a client on its way (anticipation): until it comes or the wait ends
        if (batch.hold_until != Clock::time_point::max())
          cv_.wait_until(lock, batch.hold_until);
        else
          cv_.wait(lock);
      }
      Started(batch, &model);
      more = scheduler_.queued() > 0;
    }
    // more is queued than this batch took: let another worker start on it
    if (more) cv_.notify_one();

    AnswerExpired(batch);
    if (batch.slices.empty()) continue;

    // small requests first, in a Score call of their own (their replies go out without waiting
    // for the large requests' rows of the same batch), then the rest
    ScheduledBatch small, rest;
    SplitSmallRequests(batch, &small, &rest);
    double head_us = 0;
    if (!small.slices.empty()) head_us = ScoreAndAnswer(small, *model, 0, /*measure_rate=*/false);
    if (!rest.slices.empty()) ScoreAndAnswer(rest, *model, head_us, /*measure_rate=*/true);
    // (no wake-up here: this worker looks at the queue next, and wakes another if more is queued)
  }
}

void Batcher::Started(const ScheduledBatch& batch, std::shared_ptr<const RewardModel>* model) {
  for (const Slice& s : batch.slices) {
    Job& j = jobs_.at(s.job);
    if (!j.started) {
      j.started = true;
      j.start = Clock::now();
    }
    if (!*model) *model = j.item.model;
  }
  expired_ += static_cast<int64_t>(batch.expired.size());
}

void Batcher::AnswerExpired(const ScheduledBatch& batch) {
  // past their deadline before their turn: answered, not scored
  for (uint64_t id : batch.expired)
    Answer(id, Reply::STATUS_DEADLINE_EXCEEDED,
           "deadline exceeded: the request's deadline passed before it was scored (server busy); not scored");
}

void Batcher::ExpressLoop() {
  NameThisThread("evb-express");
  for (;;) {
    ScheduledBatch batch;
    std::shared_ptr<const RewardModel> model;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      for (;;) {
        // stopping: the workers drain what is left
        if (stopping_) return;
        // the queue's next turns while they are small requests (none: the workers serve it)
        batch = scheduler_.NextExpress(Clock::now(), config_.express_rows, kSmallHeadRows);
        if (!batch.slices.empty()) break;
        const auto woken = [this] { return stopping_ || express_wake_; };
        if (batch.hold_until != Clock::time_point::max()) {
          // held back for a client on its way (anticipation): the workers are held as well
          express_cv_.wait_until(lock, batch.hold_until, woken);
        } else {
          // the next turn is larger (or past its deadline): the workers' (Submit did not wake one
          // for a small request)
          if (scheduler_.queued() > 0) cv_.notify_one();
          express_cv_.wait(lock, woken);
        }
        express_wake_ = false;
      }
      Started(batch, &model);
      ++express_batches_;
    }
    ScoreAndAnswer(batch, *model, 0, /*measure_rate=*/false);
    // (no wake-up here: the loop looks at the queue next, and wakes a worker for a larger turn)
  }
}

void Batcher::SplitSmallRequests(const ScheduledBatch& batch, ScheduledBatch* small, ScheduledBatch* rest) {
  small->model = rest->model = batch.model;
  // the whole small requests, smallest first (stable: in batch order within a size)
  std::vector<std::pair<int64_t, size_t>> candidates;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (size_t k = 0; k < batch.slices.size(); ++k) {
      const Slice& s = batch.slices[k];
      const int64_t n = s.end - s.begin;
      if (s.begin == 0 && s.end == jobs_.at(s.job).item.request.rows && n <= kSmallRequestRows)
        candidates.emplace_back(n, k);
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<bool> in_head(batch.slices.size(), false);
  int64_t head_rows = 0;
  for (const auto& [n, k] : candidates) {
    if (head_rows + n > kSmallHeadRows) break;
    in_head[k] = true;
    head_rows += n;
  }
  for (size_t k = 0; k < batch.slices.size(); ++k)
    (in_head[k] ? small : rest)->slices.push_back(batch.slices[k]);
  // nothing to gain from a split without both parts
  if (small->slices.empty() || rest->slices.empty()) {
    small->slices.clear();
    rest->slices = batch.slices;
  }
}

double Batcher::ScoreAndAnswer(const ScheduledBatch& batch, const RewardModel& model, double waited_us,
                               bool measure_rate) {
  ConcurrencyMeter::Token token;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    token = scoring_.Begin(Clock::now());
  }
  const auto start = token.start;
  std::string failure;
  try {
    Score(batch, model);
  } catch (const std::exception& e) {
    // models turn bad rows into errors at validation; this is allocation failure and the like
    failure = std::string("scoring failed: ") + e.what();
  }
  const auto end = Clock::now();
  const double us = std::chrono::duration<double, std::micro>(end - start).count();
  const auto rows = static_cast<int>(batch.rows());
  std::vector<uint64_t> finished;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++batches_;
    // the machine's rate: a call that shared the cores with others took longer by about their
    // number (server/concurrency_meter.h)
    const double sharing = scoring_.End(token, end);
    // a small head's rate is mostly per-call overhead: it would shrink the slices of every batch
    if (measure_rate && failure.empty() && us > 0) {
      const double rate = rows / us * sharing;
      auto [it, fresh] = rows_per_us_.try_emplace(&model, rate);
      if (!fresh) it->second += kRateSmoothing * (rate - it->second);
    }
    for (const Slice& s : batch.slices) {
      Job& j = jobs_.at(s.job);
      j.compute_us += us + waited_us;  // the head scored first is part of this batch's compute
      j.batch_rows = std::max(j.batch_rows, rows);
      j.rows_done += s.end - s.begin;
      if (!failure.empty()) j.failure = failure;
      // answered once every slice is done, so no worker still writes into its reply
      if (j.rows_done == j.item.request.rows) finished.push_back(s.job);
    }
  }
  for (uint64_t id : finished) {
    Job job;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = jobs_.find(id);
      if (it == jobs_.end()) continue;
      job = std::move(it->second);
      jobs_.erase(it);
      scheduler_.Release(id);
    }
    if (!job.failure.empty()) job.reply = ErrorReply(job.item.request, Reply::STATUS_INTERNAL_ERROR, job.failure);
    job.reply.queue_us = Micros(job.start - job.item.arrived());
    job.reply.compute_us = static_cast<int32_t>(job.compute_us);
    sink_(job.reply, job.item, job.batch_rows);
  }
  return us;
}

int Batcher::depth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return scheduler_.queued();
}

int Batcher::in_flight() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return scheduler_.in_flight();
}

int64_t Batcher::in_flight_rows() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return scheduler_.in_flight_rows();
}

int64_t Batcher::batches() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return batches_;
}

int64_t Batcher::express_batches() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return express_batches_;
}

int64_t Batcher::inline_batches() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return inline_batches_;
}

int64_t Batcher::expired() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return expired_;
}

int64_t Batcher::preempted() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return preempted_;
}

std::map<std::string, TenantCounters> Batcher::tenants() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return scheduler_.tenants();
}

}  // namespace evb::server
