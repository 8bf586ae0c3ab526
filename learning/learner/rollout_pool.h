#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "evblcm/policy_update.hpp"
#include "evblcm/rollout_batch.hpp"
#include "learning/rl/agent.h"
#include "learning/rl/rollout.h"
#include "learning/workers/rollout_endpoints.h"
#include "learning/workers/wire.h"
#include "protocol/auth.h"
#include "protocol/channel.h"

namespace evb::learner {

/// A rollout iteration that could not be completed: a worker reported a failure (reward_server
/// did not score its rows, a bad update, a failing environment), or batches were missing at the
/// deadline. The message names the workers and the reason.
class RolloutError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What the learner asks its workers for.
struct PoolConfig {
  std::string learner_id;  ///< empty: protocol::MakeClientId("learner"), unique per run
  std::string env;         ///< environment name the workers must run
  std::string model;       ///< reward_server model of the learned reward
  int num_workers = 1;     ///< worker ids 0 .. num_workers-1 each send one batch per iteration
  int total_steps = 1024;  ///< steps per iteration, split over the workers (StepsForWorker)
  uint64_t seed = 1;       ///< the run's seed (IterationSeed)
  bool deterministic = false;
  /// Deadline of a worker's reward_server round trips (RewardClient's per-request deadline).
  std::chrono::milliseconds reward_deadline{30000};
  /// Deadline of one iteration's collection: past it, Collect throws RolloutError naming the
  /// workers whose batches are missing.
  std::chrono::milliseconds deadline{120000};
  /// Wait before the first re-request of missing batches: at least this, and at least twice
  /// the previous iteration's collection time; doubles per re-request up to 8 times it.
  std::chrono::milliseconds rerequest_interval{1000};
  std::string policy_channel = workers::kDefaultPolicyChannel;
  std::string batch_channel = workers::kDefaultBatchChannel;
  /// Optional authentication (docs/security.md): policy updates are sealed with this key and only
  /// batches sealed with it, within auth_window and not replayed, are looked at (the others are
  /// counted as auth_rejected). Null: none. The workers must hold the same key.
  std::shared_ptr<const protocol::AuthKey> auth_key;
  std::chrono::milliseconds auth_window{10000};
};

/// Counters of a pool (monotonic).
struct PoolCounters {
  int64_t published = 0;       ///< first publications of an iteration's policy update
  int64_t republished = 0;     ///< re-requests (the update again, with the missing worker ids)
  int64_t accepted = 0;        ///< batches used
  int64_t foreign = 0;         ///< batches of another learner_id: discarded
  int64_t stale = 0;           ///< batches of another iteration: discarded
  int64_t duplicates = 0;      ///< a second batch from a worker for one iteration: discarded
  int64_t unknown_worker = 0;  ///< worker id outside [0, num_workers): discarded
  int64_t invalid = 0;         ///< shapes or values that do not check (BatchFromWire): discarded
  int64_t decode_errors = 0;   ///< not a valid rollout_batch: discarded
  int64_t shared_ids = 0;      ///< a batch from a second process claiming a worker id already answered
  int64_t auth_rejected = 0;   ///< refused by authentication (AuthError; without a key: sealed ones)
};

/// How one worker's batch went, from its message.
struct WorkerReport {
  int worker_id = 0;
  std::string instance;
  int steps = 0;
  double collect_seconds = 0;
  double score_seconds = 0;
  double env_steps_per_second = 0;  ///< steps / collect time (environment and policy only)
  int reward_requests = 0;
  int64_t client_sent = 0, client_resent = 0, client_deadline_exceeded = 0;
};

/// One iteration's batches, joined.
struct Collection {
  rl::RolloutBatch batch;             ///< every worker's batch in worker-id order (ConcatenateBatches)
  std::vector<WorkerReport> reports;  ///< in worker-id order
  double seconds = 0;                 ///< first publication to the last batch
  int rerequests = 0;                 ///< re-publications this iteration took
};

/// The learner's side of the rollout workers: publishes an iteration's policy update, gathers
/// one batch from each of num_workers workers, re-publishes (with the missing worker ids) while
/// some are missing, discards stale, foreign, duplicate, unknown and malformed batches (counted,
/// logged), validates every batch's shape and values before use, and returns them joined.
///
/// The pool owns no thread: Collect pumps the batch LCM on the caller's thread through the pump
/// function (default: batch_lcm->handleTimeout), which tests over memq:// replace to pump one
/// LCM instance and run in-process workers deterministically.
///
/// Threading: one thread calls Collect; counters() from that thread too.
class RolloutPool {
 public:
  using Pump = std::function<void(std::chrono::milliseconds)>;

  /// Publishes updates on policy_lcm and subscribes to batches on batch_lcm (the same instance
  /// for memq tests). Throws InputError for a bad config. Log lines go to log when not null.
  RolloutPool(std::shared_ptr<lcm::LCM> policy_lcm, std::shared_ptr<lcm::LCM> batch_lcm, PoolConfig config,
              std::ostream* log = nullptr);
  ~RolloutPool();
  RolloutPool(const RolloutPool&) = delete;
  RolloutPool& operator=(const RolloutPool&) = delete;

  /// Replaces how Collect waits for messages (called with the time it may wait).
  void set_pump(Pump pump) { pump_ = std::move(pump); }

  /// The batches of `iteration` (>= 1) collected with agent's actor (normaliser + policy).
  /// Throws RolloutError when a worker reports a failure or the deadline passes with batches
  /// missing; InputError for an agent whose widths differ from earlier calls.
  Collection Collect(const rl::Agent& agent, int64_t iteration);

  const PoolConfig& config() const { return config_; }
  PoolCounters counters() const;

 private:
  void OnBatch(evblcm::rollout_batch&& batch);
  void OnRejected(const protocol::Rejection& rejection);
  void Publish(int attempt, const std::vector<int32_t>& missing);
  void Log(const std::string& line);

  std::shared_ptr<lcm::LCM> policy_lcm_, batch_lcm_;
  PoolConfig config_;
  std::ostream* log_;
  Pump pump_;
  PoolCounters counters_;  ///< decode_errors and auth_rejected are the batch channel's
  std::unique_ptr<workers::RolloutChannels> channels_;

  // the iteration being collected
  int64_t iteration_ = 0;
  int obs_dim_ = 0, act_dim_ = 0;
  std::vector<uint8_t> actor_;
  std::map<int, rl::RolloutBatch> received_;
  std::map<int, WorkerReport> reports_;
  std::vector<std::string> failures_;  ///< workers' error statuses this iteration
  std::string last_invalid_;           ///< the last discarded batch's problem, for the deadline error
  double last_seconds_ = 0;            ///< the previous iteration's collection time
};

}  // namespace evb::learner
