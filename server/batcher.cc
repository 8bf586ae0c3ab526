#include "server/batcher.h"

#include <cstdio>

#include "core/base/check.h"
#include "server/request_handler.h"

namespace evb::server {

Batcher::Batcher(BatchingConfig config, ReplySink sink) : config_(config), sink_(std::move(sink)) {
  EVB_THROW_UNLESS(config_.max_batch_rows > 0, "--batch-rows must be positive, got " << config_.max_batch_rows);
  EVB_THROW_UNLESS(config_.max_queue_delay_us >= 0,
                   "--batch-delay-us must be >= 0, got " << config_.max_queue_delay_us);
  EVB_THROW_UNLESS(config_.workers > 0 && config_.workers <= 64,
                   "--batch-workers must be in [1, 64], got " << config_.workers);
}

Batcher::~Batcher() { Stop(); }

void Batcher::Start() {
  EVB_DEMAND(workers_.empty());
  stopping_ = false;
  for (int i = 0; i < config_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

void Batcher::Submit(Item item) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back(std::move(item));
  }
  cv_.notify_one();
}

void Batcher::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
}

int Batcher::depth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(queue_.size());
}

int64_t Batcher::batches() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return batches_;
}

std::vector<Batcher::Item> Batcher::TakeBatch(Clock::time_point now, Clock::time_point* wake_at) {
  std::vector<Item> batch;
  const RewardModel* model = queue_.front().model.get();
  // rows of the front's model waiting now
  int64_t rows = 0;
  for (const Item& it : queue_)
    if (it.model.get() == model) rows += it.request.rows;
  // wait for company while below the cap and inside the front's delay (not when stopping)
  const auto due = queue_.front().received + std::chrono::microseconds(config_.max_queue_delay_us);
  if (!stopping_ && rows < config_.max_batch_rows && now < due) {
    *wake_at = due;
    return batch;
  }
  // the front always goes; then same-model requests in arrival order while they fit
  int64_t taken = 0;
  for (auto it = queue_.begin(); it != queue_.end();) {
    const bool same = it->model.get() == model;
    if (same && (batch.empty() || taken + it->request.rows <= config_.max_batch_rows)) {
      taken += it->request.rows;
      batch.push_back(std::move(*it));
      it = queue_.erase(it);
      if (taken >= config_.max_batch_rows) break;
    } else {
      ++it;
    }
  }
  ++batches_;
  return batch;
}

void Batcher::WorkerLoop() {
  for (;;) {
    std::vector<Item> batch;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      for (;;) {
        if (queue_.empty()) {
          if (stopping_) return;
          cv_.wait(lock);
          continue;
        }
        Clock::time_point wake_at;
        batch = TakeBatch(Clock::now(), &wake_at);
        if (!batch.empty()) break;
        cv_.wait_until(lock, wake_at);
      }
    }
    // more may be queued than this batch took: let another worker start on it
    cv_.notify_one();

    // score the batch and hand out the replies
    std::vector<const evblcm::reward_request*> requests;
    requests.reserve(batch.size());
    int batch_rows = 0;
    for (const Item& it : batch) {
      requests.push_back(&it.request);
      batch_rows += it.request.rows;
    }
    const auto start = Clock::now();
    std::vector<evblcm::reward_reply> replies;
    try {
      replies = ScoreBatch(requests, *batch.front().model);
    } catch (const std::exception& e) {
      // ScoreBatch turns model failures into replies; this is allocation failure and the like
      replies.clear();
      for (const auto* r : requests)
        replies.push_back(ErrorReply(*r, evblcm::reward_reply::STATUS_INTERNAL_ERROR,
                                     std::string("batch failed: ") + e.what()));
    }
    const auto end = Clock::now();
    const auto us = [](Clock::duration d) {
      return static_cast<int32_t>(std::chrono::duration_cast<std::chrono::microseconds>(d).count());
    };
    for (size_t k = 0; k < batch.size(); ++k) {
      replies[k].queue_us = us(start - batch[k].received);
      replies[k].compute_us = us(end - start);
      sink_(replies[k], batch[k], batch_rows);
    }
  }
}

}  // namespace evb::server
