#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/model.h"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"

namespace evb::server {

/// How admitted requests are coalesced into Score calls (documented defaults, docs/server.md).
struct BatchingConfig {
  /// Rows one Score call may take; requests of the same model are coalesced up to it (a single
  /// larger request is scored alone, never split).
  int max_batch_rows = 8192;
  /// How long the oldest queued request may wait for others to join its batch. 0: a batch is
  /// whatever is queued when a worker is free (coalescing happens only under load).
  int max_queue_delay_us = 0;
  /// Threads forming and scoring batches (each Score call is itself parallel on TBB).
  int workers = 2;
};

/// The dynamic batcher: a FIFO of admitted requests and worker threads that take the oldest
/// request plus every queued request of the same model (the same loaded version) up to the row
/// cap, score them with one ScoreBatch call and hand each reply to the sink. Admission bounds are
/// the caller's (RewardServer): Submit never blocks and never drops.
///
/// Threading: Submit and depth from any thread; Start and Stop from the owner.
class Batcher {
 public:
  using Clock = std::chrono::steady_clock;
  /// One admitted request and the model version it was validated against.
  struct Item {
    evblcm::reward_request request;
    std::shared_ptr<const RewardModel> model;
    Clock::time_point received;
  };
  /// Called on a worker thread once per request, with queue_us and compute_us filled in and the
  /// rows of the batch the request was part of. Must not throw.
  using ReplySink = std::function<void(evblcm::reward_reply& reply, const Item& item, int batch_rows)>;

  Batcher(BatchingConfig config, ReplySink sink);
  ~Batcher();
  Batcher(const Batcher&) = delete;
  Batcher& operator=(const Batcher&) = delete;

  void Start();
  /// Queues an admitted request (never blocks).
  void Submit(Item item);
  /// Scores everything still queued, then joins the workers.
  void Stop();
  /// Requests queued and not yet taken by a worker.
  int depth() const;
  /// Batches scored so far.
  int64_t batches() const;

 private:
  void WorkerLoop();
  /// Under the lock: removes and returns the next batch, or an empty one if the front should
  /// wait longer for company (then *wake_at says until when).
  std::vector<Item> TakeBatch(Clock::time_point now, Clock::time_point* wake_at);

  BatchingConfig config_;
  ReplySink sink_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  bool stopping_ = false;
  int64_t batches_ = 0;
  std::vector<std::thread> workers_;
};

}  // namespace evb::server
