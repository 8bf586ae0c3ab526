#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "client/reward_client.h"
#include "evblcm/policy_update.hpp"
#include "evblcm/rollout_batch.hpp"
#include "learning/rl/rollout.h"
#include "learning/sim/environment.h"
#include "learning/workers/rollout_endpoints.h"
#include "learning/workers/wire.h"
#include "protocol/auth.h"
#include "protocol/channel.h"

namespace evb::workers {

/// Most steps one worker collects per update (a larger share is refused as a bad update).
inline constexpr int kMaxWorkerSteps = 1 << 20;

/// Who a worker is and what it serves.
struct WorkerConfig {
  int worker_id = 0;  ///< answers updates whose num_workers exceeds it
  std::string env;    ///< the environment it runs (an update naming another is refused)
  std::string model;  ///< the reward model it expects (an update naming another is refused)
  uint64_t seed = 0;  ///< mixed into every iteration's generator (IterationSeed)
  std::string policy_channel = kDefaultPolicyChannel;
  std::string batch_channel = kDefaultBatchChannel;
  int reward_chunk_rows = 4096;  ///< rows per reward_server request (sent concurrently)
  int env_attempts = 3;          ///< collections tried when the environment fails (MuJoCo warnings)
  std::string instance_id;       ///< empty: protocol::MakeClientId("worker")
  /// Optional authentication (docs/security.md): only policy updates sealed with this key, within
  /// auth_window and not replayed, are looked at (the others are counted as auth_rejected);
  /// batches are sealed with it, afresh at every publication. Null: none.
  std::shared_ptr<const protocol::AuthKey> auth_key;
  std::chrono::milliseconds auth_window{10000};
};

/// Counters of one worker (monotonic).
struct WorkerCounters {
  int64_t updates = 0;        ///< policy updates decoded
  int64_t not_for_me = 0;     ///< updates for other worker ids (num_workers, missing list)
  int64_t stale = 0;          ///< updates older than the iteration last answered for that learner
  int64_t decode_errors = 0;  ///< messages on the policy channel that are not a valid policy_update
  int64_t batches = 0;        ///< batches collected and published (any status)
  int64_t failed = 0;         ///< of those, with a status other than OK
  int64_t resends = 0;        ///< cached batches published again on a re-request
  int64_t auth_rejected = 0;  ///< refused by authentication (AuthError; without a key: sealed ones)
};

/// A rollout worker: one environment, one RewardClient. On a new (learner_id, iteration) policy
/// update it loads the actor (rl::Agent::LoadActor), collects its share of the steps with
/// rl::RolloutCollector (episodes continue across iterations of one learner), asks reward_server
/// for the learned reward of every (s_t, executed a_t) row (the true reward is recorded for
/// evaluation only), and publishes a rollout_batch. It caches the last batch and publishes it
/// again when the learner re-publishes the same iteration with this worker's id missing. Bad
/// messages are counted and logged, never fatal; a failure to get rewards is answered with
/// STATUS_REWARD_FAILED, never with made-up rewards.
///
/// The worker owns no thread: Poll pumps the policy LCM and then does the pending work on the
/// caller's thread, so tests over memq:// can pump one LCM instance from one thread and call
/// RunPending themselves. Queued updates are coalesced: only the newest acceptable one is
/// worked on, and several re-requests of the cached batch give one resend.
///
/// Threading: one thread calls Poll / RunPending / Serve; counters() from that thread too.
class RolloutWorker {
 public:
  /// Subscribes to policy updates on policy_lcm and publishes batches on batch_lcm (the same
  /// instance for memq tests); `rewards` must outlive the worker. Throws InputError for an
  /// unknown environment or a bad config. Log lines go to log when not null.
  RolloutWorker(std::shared_ptr<lcm::LCM> policy_lcm, std::shared_ptr<lcm::LCM> batch_lcm,
                client::RewardClient& rewards, WorkerConfig config, std::ostream* log = nullptr);
  ~RolloutWorker();
  RolloutWorker(const RolloutWorker&) = delete;
  RolloutWorker& operator=(const RolloutWorker&) = delete;

  /// Pumps the policy LCM (waits up to timeout for a first message, then drains what is queued)
  /// and runs RunPending. Returns whether a batch was published.
  bool Poll(std::chrono::milliseconds timeout);
  /// Publishes what the received updates ask for: a resend of the cached batch, or a new batch.
  /// Returns whether a batch was published.
  bool RunPending();
  /// Polls until should_stop() returns true (checked every poll_interval).
  void Serve(const std::function<bool()>& should_stop,
             std::chrono::milliseconds poll_interval = std::chrono::milliseconds(50));

  const WorkerConfig& config() const { return config_; }
  WorkerCounters counters() const;
  /// The last batch this worker published (its message, as sent), if any.
  const std::optional<evblcm::rollout_batch>& last_batch() const { return last_batch_; }

 private:
  void OnUpdate(evblcm::policy_update&& update);
  void OnRejected(const protocol::Rejection& rejection);
  /// An empty STATUS_OK answer to the update (its ids and this worker's).
  evblcm::rollout_batch Answer(const evblcm::policy_update& update) const;
  /// Collects and scores the update's batch; every failure becomes a status in the message.
  evblcm::rollout_batch Work(const evblcm::policy_update& update);
  void Log(const std::string& line);

  std::shared_ptr<lcm::LCM> policy_lcm_, batch_lcm_;
  client::RewardClient& rewards_;
  WorkerConfig config_;
  std::ostream* log_;
  std::unique_ptr<sim::Environment> env_;
  rl::RolloutCollector collector_;

  std::optional<evblcm::policy_update> pending_;  ///< the newest update to work on
  bool resend_requested_ = false;                 ///< a re-request of the cached batch arrived
  std::string learner_id_;                        ///< the learner the collector's episode belongs to
  int64_t last_iteration_ = 0;                    ///< the newest iteration answered for learner_id_
  std::optional<evblcm::rollout_batch> last_batch_;
  std::vector<uint8_t> last_bytes_;  ///< the encoded last batch (unsealed)
  WorkerCounters counters_;          ///< decode_errors and auth_rejected are the update channel's
  std::unique_ptr<RolloutChannels> channels_;
};

}  // namespace evb::workers
