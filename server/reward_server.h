#pragma once

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include <tbb/task_group.h>

#include "server/model_store.h"
#include "server/request_handler.h"

namespace evb::server {

/// Channels and limits of a reward server (documented defaults).
struct ServerConfig {
  std::string request_channel = "EVB_REWARD_REQUEST";
  /// Replies go to reply_prefix + client_id, so a worker decodes only its own replies.
  std::string reply_prefix = "EVB_REWARD_REPLY_";
  RequestLimits limits;
  /// Admitted requests scoring at once; one more is answered REJECTED_OVERLOADED at once.
  int max_in_flight = 64;
};

/// Request counters (monotonic).
struct ServerCounters {
  int64_t requests = 0;  ///< messages received on the request channel
  int64_t rows = 0;      ///< rows scored
  int64_t errors = 0;    ///< requests answered with an error status, or unanswerable
  int64_t rejected_overloaded = 0;
};

/// The reward server's LCM loop: one dispatch thread pumps LCM; every request is decoded and
/// validated there inside one try, admitted requests are scored on TBB and their replies
/// published from the worker. No exception ever unwinds through LCM's C callback.
///
/// This is the first slice of issue 3: no coalescing of requests into batches yet.
/// Threading: Start/Stop from one owner thread; counters() from any thread.
class RewardServer {
 public:
  /// Requests are received on request_lcm and replies published on reply_lcm (two udpm ports,
  /// so clients never receive each other's requests; the same instance for memq tests). Both
  /// must outlive the server; models too.
  RewardServer(lcm::LCM& request_lcm, lcm::LCM& reply_lcm, const ModelStore& models, ServerConfig config);
  ~RewardServer();
  RewardServer(const RewardServer&) = delete;
  RewardServer& operator=(const RewardServer&) = delete;

  /// Starts the dispatch thread.
  void Start();
  /// Stops taking requests, waits for the ones scoring to be answered, joins.
  void Stop();
  ServerCounters counters() const;

  /// Whether a client id can name a reply channel: 1-40 of [A-Za-z0-9_-].
  static bool ValidClientId(const std::string& id);

 private:
  void OnRequest(const lcm::ReceiveBuffer* buffer, const std::string& channel);
  void PublishReply(const evblcm::reward_reply& reply);

  lcm::LCM& lcm_;
  lcm::LCM& reply_lcm_;
  const ModelStore& models_;
  ServerConfig config_;
  lcm::Subscription* subscription_ = nullptr;
  tbb::task_group scoring_;
  std::thread dispatch_;
  std::atomic<bool> running_{false};
  std::atomic<int> in_flight_{0};
  std::atomic<int64_t> requests_{0}, rows_{0}, errors_{0}, rejected_{0};
};

}  // namespace evb::server
