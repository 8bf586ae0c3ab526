#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "evblcm/server_status.hpp"
#include "protocol/auth.h"
#include "protocol/endpoints.h"
#include "server/batcher.h"
#include "server/latency_window.h"
#include "server/model_store.h"
#include "server/request_handler.h"

namespace evb::server {

/// Channels, limits and batching of a reward server (documented defaults, docs/server.md).
struct ServerConfig {
  std::string request_channel = protocol::kDefaultRequestChannel;
  /// Replies go to reply_prefix + client_id, so a worker decodes only its own replies.
  std::string reply_prefix = protocol::kDefaultReplyPrefix;
  /// server_status goes here, on the reply LCM, every status_period_ms (0: only at start/stop).
  std::string status_channel = protocol::kDefaultStatusChannel;
  int status_period_ms = 1000;
  RequestLimits limits;
  /// Admission bound: requests admitted and not yet answered (queued + scoring). One more is
  /// answered REJECTED_OVERLOADED at once.
  int max_in_flight = 64;
  /// Admission bound on the rows those requests carry (bounds the server's memory).
  int64_t max_queued_rows = 1 << 20;
  BatchingConfig batching;
  /// Names this server in its status (default: host:pid).
  std::string server_id;
  /// Optional authentication (docs/security.md): only requests sealed with this key, within
  /// auth_window of this host's clock and not replayed, are looked at (the others are counted as
  /// auth_rejected and get no reply); replies are sealed with it. Null: none.
  std::shared_ptr<const protocol::AuthKey> auth_key;
  std::chrono::milliseconds auth_window{10000};
};

/// Counters since start (monotonic), errors by kind.
struct ServerCounters {
  int64_t requests = 0;  ///< messages received on the request channel
  int64_t replies_ok = 0;
  int64_t rows = 0;  ///< rows scored
  int64_t batches = 0;
  int64_t rejected_overloaded = 0;
  int64_t duplicate_requests = 0;  ///< retries of a request still in flight: ignored
  int64_t decode_errors = 0;       ///< undecodable: nobody to answer
  int64_t client_id_errors = 0;    ///< unusable client id: nobody to answer
  int64_t bad_request = 0;
  int64_t unknown_model = 0;
  int64_t too_large = 0;
  int64_t internal_errors = 0;
  int64_t publish_errors = 0;
  int64_t auth_rejected = 0;  ///< refused by authentication (AuthError): no reply
  /// Requests answered with an error status, or unanswerable (every kind above but overload).
  int64_t errors() const {
    return decode_errors + client_id_errors + bad_request + unknown_model + too_large + internal_errors +
           auth_rejected;
  }
};

/// The reward server's LCM loop. One dispatch thread pumps LCM; every request is decoded,
/// validated and admitted there inside one try (no exception unwinds through LCM's C callback);
/// admitted requests go to the dynamic batcher, whose workers score coalesced batches and publish
/// each reply. A status thread publishes server_status periodically.
///
/// Threading: Start/Stop from one owner thread; counters() and Status() from any thread.
class RewardServer {
 public:
  /// Requests are received on request_lcm, replies and status published on reply_lcm (two udpm
  /// ports, so clients never receive each other's requests; the same instance for memq tests).
  /// Both must outlive the server; models too.
  RewardServer(lcm::LCM& request_lcm, lcm::LCM& reply_lcm, const ModelStore& models, ServerConfig config);
  ~RewardServer();
  RewardServer(const RewardServer&) = delete;
  RewardServer& operator=(const RewardServer&) = delete;

  /// Subscribes and starts the dispatch, batcher and status threads.
  void Start();
  /// Stops taking requests, answers every admitted one, publishes a last status, joins.
  void Stop();
  ServerCounters counters() const;
  /// The status message as it would be published now.
  evblcm::server_status Status(bool stopping = false) const;

 private:
  void OnRequest(const lcm::ReceiveBuffer* buffer, const std::string& channel);
  void Admit(evblcm::reward_request request, std::shared_ptr<const RewardModel> model);
  void OnReply(evblcm::reward_reply& reply, const Batcher::Item& item);
  void PublishReply(evblcm::reward_reply& reply);
  void PublishStatus(bool stopping);
  void StatusLoop();

  lcm::LCM& lcm_;
  lcm::LCM& reply_lcm_;
  const ModelStore& models_;
  ServerConfig config_;
  lcm::Subscription* subscription_ = nullptr;
  Batcher batcher_;
  LatencyWindow latency_;
  std::thread dispatch_, status_;
  std::atomic<bool> running_{false};
  std::mutex status_mutex_;
  std::condition_variable status_cv_;
  int64_t start_utime_ = 0;
  std::atomic<int> in_flight_{0};
  std::mutex ids_mutex_;
  std::set<std::pair<std::string, int64_t>> in_flight_ids_;  ///< (client_id, request_id) admitted
  std::atomic<int64_t> queued_rows_{0};
  std::atomic<int64_t> requests_{0}, replies_ok_{0}, rows_{0}, rejected_{0}, duplicates_{0},
      decode_errors_{0}, client_id_errors_{0}, bad_request_{0}, unknown_model_{0}, too_large_{0},
      internal_errors_{0}, publish_errors_{0}, auth_rejected_{0};
  std::unique_ptr<protocol::AuthSealer> sealer_;      // with config_.auth_key
  std::unique_ptr<protocol::AuthVerifier> verifier_;  // with config_.auth_key
};

}  // namespace evb::server
