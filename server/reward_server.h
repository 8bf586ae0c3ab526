#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "evblcm/server_status.hpp"
#include "evblcm/tenant_status.hpp"
#include "protocol/auth.h"
#include "protocol/channel.h"
#include "protocol/endpoints.h"
#include "protocol/server_counters.h"
#include "protocol/udpm_receiver.h"
#include "server/batcher.h"
#include "server/latency_window.h"
#include "server/metrics.h"
#include "server/model_store.h"
#include "server/reply_lanes.h"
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
  /// Admission bounds over all clients: requests admitted and not yet answered (queued +
  /// scoring), and their rows (bounds the server's memory). When full, a client over its fair
  /// share is answered REJECTED_OVERLOADED, and a client within it takes the room of the newest
  /// queued request of the client most over its share (server/scheduler.h); per-client bounds
  /// are batching.scheduling's.
  int max_in_flight = 256;
  int64_t max_queued_rows = 1 << 20;
  BatchingConfig batching;
  /// Names this server in its status (default: host:pid).
  std::string server_id;
  /// Optional authentication (docs/security.md): only requests sealed with this key, within
  /// auth_window of this host's clock and not replayed, are looked at (the others are counted as
  /// auth_rejected and get no reply); replies are sealed with it. Null: none.
  std::shared_ptr<const protocol::AuthKey> auth_key;
  std::chrono::milliseconds auth_window{10000};
  /// The URLs of the request and reply LCM instances, for reply ports (a request's reply_port:
  /// its replies on reply_url with that port, server/reply_lanes.h); empty when the instances
  /// come from elsewhere (then every reply goes on the reply instance). A reply port equal to
  /// the request URL's port is refused.
  std::string request_url, reply_url;
  /// How requests are read: true, the dispatch thread reads request_url's socket itself
  /// (protocol::UdpmReceiver: no LCM receive thread and notify pipe between, and many datagrams
  /// a system call; request_url must be udpm and request_lcm is then not subscribed); false, it
  /// pumps request_lcm. reward_server sets it for a udpm URL (--request-receiver).
  bool direct_receive = false;
  /// Reply ports kept open at once (least recently used closed first).
  int max_reply_ports = 128;  // each costs three descriptors (LCM's send socket and notify pipe)
};

/// Counters since start (monotonic), errors by kind: the table in protocol/server_counters.h.
using ServerCounters = protocol::ServerCounters;

/// The reward server's LCM loop. One dispatch thread reads the request socket (or pumps LCM); every request arrives through
/// the request channel (protocol::Channel: opened, decoded checked, counted, no exception
/// unwinding through LCM's C callback) and is validated and admitted there;
/// admitted requests go to the dynamic batcher, whose workers score coalesced batches and publish
/// each reply. A status thread publishes server_status periodically.
///
/// Threading: Start/Stop from one owner thread; counters() and Status() from any thread.
class RewardServer {
 public:
  /// Requests are received on request_lcm, replies and status published through reply_publisher (two udpm
  /// ports, so clients never receive each other's requests). request_lcm and models must outlive
  /// the server.
  RewardServer(lcm::LCM& request_lcm, std::shared_ptr<protocol::Publisher> reply_publisher,
               const ModelStore& models, ServerConfig config);
  /// The same with replies and status published on reply_lcm (the same instance as request_lcm
  /// for memq tests), which must outlive the server.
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
  /// What a metrics scrape shows (server/metrics.h), built now.
  MetricsSnapshot Metrics() const;
  /// The receive buffer the kernel granted the request socket, and the largest request it holds
  /// while the server is busy, for the status message (the owner measures them after Start).
  void SetReceiveBuffer(int64_t so_rcvbuf, int64_t max_request_bytes);

  /// The newest reward_request version answered (versions 1 and 2 too: protocol/decoders.h).
  static constexpr int32_t kProtocolVersion = 5;
  /// Clients listed in the status message, at most (the metrics endpoint lists all it keeps).
  static constexpr size_t kStatusTenants = 64;
  /// Nice levels the status thread runs below the server's other threads: its summaries (a
  /// window per listed client, once a period) yield to the requests' threads.
  static constexpr int kStatusNice = 10;

 private:
  void OnRequest(evblcm::reward_request&& request);
  void OnRejected(const protocol::Rejection& rejection);
  void Admit(evblcm::reward_request request, std::shared_ptr<const RewardModel> model);
  void OnReply(evblcm::reward_reply& reply, const Batcher::Item& item);
  /// The reply's latency into the histogram and, answered OK, the server's and its client's
  /// windows; a failure is logged as internal, never thrown.
  void RecordLatency(const evblcm::reward_reply& reply, const Batcher::Item& item);
  /// On the client's reply port (0: the reply URL).
  /// Publishes on the request's reply lane: its reply_port (0: the reply URL) on its reply_group
  /// ("": the reply URL's group).
  void PublishReply(evblcm::reward_reply& reply, int32_t reply_port, const std::string& reply_group);
  void PublishStatus(bool stopping);
  void StatusLoop();
  /// Records an answered-OK latency in the client's (or group's) window, made on first use;
  /// under the map's lock, which the status holds only to take the windows it summarises.
  void RecordTenantLatency(const std::string& tenant, double us);
  /// The windows of these tenants (null for one without), taken under the map's lock in one pass;
  /// the caller summarises them outside it, so the replies' RecordTenantLatency never waits for a sort.
  std::vector<std::shared_ptr<const LatencyWindow>> TenantWindows(
      const std::vector<std::string>& tenants) const;
  static constexpr size_t kMaxTenantWindows = 1024;
  static constexpr int kTenantLatencyWindow = 1024;

  lcm::LCM& lcm_;  // requests: pumped by the dispatch thread (unless direct_receive)
  std::unique_ptr<protocol::UdpmReceiver> receiver_;  // with direct_receive: read by the dispatch thread
  const ModelStore& models_;
  ServerConfig config_;
  Batcher batcher_;
  LatencyWindow latency_;
  LatencyHistogram histogram_;  // every answered request, for the metrics endpoint
  mutable std::mutex tenant_mutex_;
  std::map<std::string, std::shared_ptr<LatencyWindow>> tenant_latency_;
  std::atomic<int64_t> recv_buf_bytes_{0}, max_request_bytes_{0};
  // the direct receiver's counts of datagrams that were not (whole) requests, copied by the
  // dispatch thread after each read for the metrics scrape
  std::atomic<int64_t> rx_malformed_{0}, rx_too_large_{0}, rx_abandoned_{0};
  std::thread dispatch_, status_;
  std::atomic<bool> running_{false};
  std::mutex status_mutex_;
  std::condition_variable status_cv_;
  int64_t start_utime_ = 0;
  std::mutex ids_mutex_;
  std::set<std::pair<std::string, int64_t>> in_flight_ids_;  ///< (client_id, request_id) admitted
  /// Adds one to a counter (from any thread); returns its new value.
  int64_t Count(int64_t ServerCounters::*counter);
  /// The counters the server keeps itself, updated through std::atomic_ref (requests,
  /// decode_errors and auth_rejected are the request channel's, batches the batcher's).
  ServerCounters counts_;
  protocol::Channel<evblcm::reward_request> requests_;
  int request_port_ = 0;  // the request URL's udpm port (0: unknown or another provider)
  std::shared_ptr<protocol::Publisher> reply_publisher_;  // the reply URL's (the shared lane, status)
  ReplyLanes replies_;  // published to reply_prefix + client_id, on the client's reply port
  protocol::Channel<evblcm::server_status> status_channel_;  // sealed like every message when keyed
};

}  // namespace evb::server
