#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <future>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/base/types.h"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "client/buffer_pool.h"
#include "client/piece_sizer.h"
#include "evblcm/server_status.hpp"
#include "protocol/auth.h"
#include "protocol/channel.h"
#include "protocol/endpoints.h"
#include "protocol/udpm_receiver.h"

namespace evb::client {

/// How a score request ended. Everything but kOk carries a reason in ScoreResult::error.
enum class ScoreStatus {
  kOk,
  kBadRequest,        ///< the server refused the rows (sizes, dimensions, values)
  kUnknownModel,      ///< the server holds no model of that name
  kTooLarge,          ///< more rows or columns than the server's caps
  kServerError,       ///< the server failed scoring (STATUS_INTERNAL_ERROR)
  kDeadlineExceeded,  ///< no usable reply before the deadline, retries included
  kInvalidArgument,   ///< refused before sending (shape mismatch, non-finite value, no model name)
  kClosed,            ///< the client was destroyed while the request was pending
};

/// "ok", "bad_request", ... (as the tools print them).
const char* ScoreStatusName(ScoreStatus status);

/// The outcome of one score request: typed, never an exception across threads.
struct ScoreResult {
  ScoreStatus status = ScoreStatus::kOk;
  std::string error;
  Vector omega;                ///< support score per row (kOk only)
  Vector reward;               ///< reward per row (kOk only)
  int attempts = 0;            ///< sends, first included
  int overloaded_replies = 0;  ///< REJECTED_OVERLOADED answers ridden out
  double latency_us = 0;       ///< first send to the accepted reply (or to the failure)
  int32_t queue_us = 0;        ///< the accepted reply's server-side queue time
  int32_t compute_us = 0;      ///< the accepted reply's server-side batch compute time
  /// How long the accepted reply waited in the client's own reply port (kernel receipt to the
  /// client thread's read; SO_TIMESTAMPNS): the part of latency_us that is this host's scheduling
  /// of the client. -1 when not known (a reply read through LCM's reply URL, not a reply port).
  double reply_wait_us = -1;
  bool ok() const { return status == ScoreStatus::kOk; }
};

/// Where the server is and how to ride out loss (docs/protocol.md, "retries and deadlines").
struct ClientConfig {
  /// Request URL; empty: LCM_DEFAULT_URL, else protocol::kDefaultLcmUrl.
  std::string lcm_url;
  /// Reply URL; empty: protocol::ReplyUrlFor(lcm_url) (the udpm port plus one).
  std::string reply_lcm_url;
  std::string request_channel = protocol::kDefaultRequestChannel;
  std::string reply_prefix = protocol::kDefaultReplyPrefix;
  /// Empty: protocol::MakeClientId("evb"), unique per process and run.
  std::string client_id;
  /// Requests sent and not yet finished; further calls wait for a slot (within their deadline).
  int max_in_flight = 8;
  /// Deadline of a request that does not give its own.
  std::chrono::milliseconds deadline{30000};
  /// The first resend of a request with no reply waits the retransmission timeout: the smoothed
  /// round trip plus four times its deviation (as TCP's RTO; every reply echoes its attempt's send
  /// time), at least retry_interval and at most max_retry_interval; before any reply,
  /// retry_interval.
  /// Later resends back off by `backoff` per attempt up to max_retry_interval (an overloaded
  /// answer backs off the same way).
  std::chrono::milliseconds retry_interval{250};
  double backoff = 2.0;
  std::chrono::milliseconds max_retry_interval{4000};
  /// Optional authentication (docs/security.md): requests are sealed with this key and replies
  /// must be sealed with it, within auth_window, and not replayed; others are discarded and
  /// counted. Null: none (the server must not require it either).
  std::shared_ptr<const protocol::AuthKey> auth_key;
  std::chrono::milliseconds auth_window{10000};
  /// The server's priority class of this client's requests: 0 bulk (training), 1 evaluation,
  /// 2 interactive (docs/server.md "Scheduling").
  int priority = 0;
  /// Whose fair share the requests count against: "" for this client's own id, or a name that
  /// several clients share (e.g. one learner's rollout workers). 1-40 of [A-Za-z0-9_-].
  std::string group;
  /// The largest request sent in one message, in bytes: a call with more rows is sent as pieces
  /// that fit (replies reassembled in order; rows are scored independently, so the scores are
  /// the same bits). 0: what the server's status says it holds (its granted receive buffer),
  /// and until a status arrives what the URL's recv_buf_size holds. The piece size halves after
  /// a piece's sends were lost and grows back after clean ones (client/piece_sizer.h).
  int64_t max_request_bytes = 0;
  /// Where the server's status is read (on the reply URL) for its max_request_bytes.
  std::string status_channel = protocol::kDefaultStatusChannel;
  /// Where the server sends this client's replies (docs/protocol.md "Reply ports"):
  /// kAutoReplyPort picks a UDP port free on this host for a udpm reply URL (any other provider:
  /// 0); 0 is the reply URL itself, shared with every client on it; N is the reply URL with port
  /// N. On a port of its own a client's process receives only its own replies, not every
  /// client's. It listens on the reply URL too, for the status and for a reply the server could
  /// not send to the port. A server of protocol version 3 or later is needed for a port.
  int reply_port = kAutoReplyPort;
  static constexpr int kAutoReplyPort = -1;
  /// The multicast group of the reply port ("": the reply URL's). A group per worker host (its
  /// clients all listen on it, each on its own port) keeps other hosts' replies off this host's
  /// link (docs/scaling.md); it needs a reply port and a server of protocol version 4 or later.
  std::string reply_group;
  /// Send the rows in float32 (half the request bytes; needs a server of protocol version 5 or
  /// later). The reply is then reward_score's of the rows rounded to float32; with a float32
  /// model (evb's default) that rounding is about what its kernels do anyway
  /// (docs/protocol.md "Float32 rows").
  bool float32_rows = false;
};

/// Counters of one client (monotonic).
struct ClientStats {
  int64_t sent = 0;               ///< first sends
  int64_t resent = 0;             ///< retries after a timeout or an overloaded answer
  int64_t replies = 0;            ///< replies received on this client's channel
  int64_t stale_replies = 0;      ///< for a request already finished (duplicate or late): discarded
  int64_t malformed_replies = 0;  ///< undecodable, or rows not matching the request: discarded
  int64_t overloaded = 0;
  int64_t deadline_exceeded = 0;
  int64_t auth_rejected = 0;  ///< replies refused by authentication (AuthError): discarded
  double rto_ms = 0;          ///< the current retransmission timeout
  int64_t pieces = 0;         ///< requests sent as pieces of a larger call
  int64_t piece_bytes = 0;    ///< the piece size now
  int64_t piece_shrinks = 0;  ///< times it halved after lost sends
};

/// A client of reward_server: scores batches of state-action rows, synchronously or
/// asynchronously, with per-request deadlines, retries with backoff for lost requests or
/// replies, replies matched by request id (duplicates and late replies discarded), and a bound
/// on requests in flight.
///
/// A retry resends the same request id; any reply to it carries the same rows' scores, so the
/// first usable one wins. Request ids count up from 1 within a client id that is unique per run.
///
/// Threading: every method is safe for concurrent callers. One internal thread receives replies
/// and runs retries; callbacks of ScoreAsync run on it (keep them short, and never call the
/// blocking Score from one). ScoreAsync from a callback never blocks: with every in-flight slot
/// taken the request waits in line, in order, and is sent when a slot frees, so a callback may
/// send the next request (a closed loop on one thread, as reward_load's).
class RewardClient {
 public:
  using Callback = std::function<void(ScoreResult)>;

  /// Opens both LCM URLs; throws InputError naming the URL (and the multicast fix) if one fails.
  explicit RewardClient(ClientConfig config = {});
  /// Uses given LCM instances (the same one twice for memq://): the client pumps reply_lcm on
  /// its own thread, so nothing else may call handle on it. The URLs in config are ignored.
  RewardClient(std::shared_ptr<lcm::LCM> request_lcm, std::shared_ptr<lcm::LCM> reply_lcm,
               ClientConfig config);
  /// Pending requests finish with kClosed.
  ~RewardClient();
  RewardClient(const RewardClient&) = delete;
  RewardClient& operator=(const RewardClient&) = delete;

  /// Scores rows [obs, act] with the named model and waits for the result.
  ScoreResult Score(const std::string& model, RowsRef obs, RowsRef act,
                    std::optional<std::chrono::milliseconds> deadline = std::nullopt);
  /// Sends and returns at once (after waiting for an in-flight slot, within the deadline).
  std::future<ScoreResult> ScoreAsync(const std::string& model, RowsRef obs, RowsRef act,
                                      std::optional<std::chrono::milliseconds> deadline = std::nullopt);
  /// As above; `done` runs exactly once, on the client's thread (or on the caller's if the
  /// request fails before it is sent). Exceptions from `done` are caught and dropped.
  void ScoreAsync(const std::string& model, RowsRef obs, RowsRef act, Callback done,
                  std::optional<std::chrono::milliseconds> deadline = std::nullopt);

  const std::string& client_id() const { return config_.client_id; }
  /// The port the server sends replies to (0: the reply URL), resolved at construction.
  int reply_port() const { return reply_port_; }
  const ClientConfig& config() const { return config_; }
  ClientStats stats() const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Pending {
    std::shared_ptr<const std::vector<uint8_t>> encoded;  ///< the request as sent, for resends
    int rows = 0;
    Clock::time_point first_send, deadline, next_send;
    std::chrono::milliseconds interval{0};
    int attempts = 0;
    int overloaded = 0;
    std::string last_problem;
    Callback done;
  };

  /// A request submitted on the client's own thread (from a callback) while every in-flight slot
  /// is taken: it waits here rather than block the thread that frees slots, and is sent when one
  /// frees (or fails at its deadline).
  struct Deferred {
    evblcm::reward_request request;
    Clock::time_point deadline;
    Callback done;
  };

  /// Sends a call as one request, or as pieces that fit (SubmitOne each, results reassembled).
  void Submit(const std::string& model, RowsRef obs, RowsRef act, Callback done,
              std::optional<std::chrono::milliseconds> deadline);
  void SubmitOne(const std::string& model, RowsRef obs, RowsRef act, Callback done,
                 std::optional<std::chrono::milliseconds> deadline);
  void OnReply(evblcm::reward_reply&& reply);
  void Pump();
  /// Resends what is due and fails what is past its deadline.
  void RunTimers(Clock::time_point now);
  /// Under mutex_: gives the request its id and send time, encodes it and records it pending;
  /// the caller publishes the bytes once the lock is released.
  std::shared_ptr<const std::vector<uint8_t>> SendLocked(evblcm::reward_request* r, Clock::time_point deadline,
                                                         Callback done);
  /// On the client's thread: sends deferred requests while slots are free, and fails those past
  /// their deadline.
  void SendDeferred(Clock::time_point now);
  /// Removes a pending request and runs its callback with the result (outside the lock).
  void Finish(int64_t id, ScoreResult result);
  void Publish(const std::vector<uint8_t>& encoded);
  /// Publishes a copy with send_utime restamped to now.
  /// Publishes a copy of an encoded request restamped for this attempt: its send time now and,
  /// in deadline_us, the time left to `deadline` (so the server drops a resend the client will
  /// have given up on by then, rather than score it).
  void Resend(const std::vector<uint8_t>& encoded, Clock::time_point deadline);
  /// The next retry interval after `interval`: times backoff, capped, with +-20% jitter.
  std::chrono::milliseconds NextInterval(std::chrono::milliseconds interval);
  void Start();

  ClientConfig config_;
  std::shared_ptr<protocol::Publisher> request_publisher_;  // requests go out here
  std::shared_ptr<lcm::LCM> reply_lcm_;
  // the reply URL with reply_port_ (null when 0), read by the pump thread itself
  std::unique_ptr<protocol::UdpmReceiver> port_receiver_;
  int reply_port_ = 0;
  std::unique_ptr<protocol::Channel<evblcm::reward_request>> requests_;
  std::unique_ptr<protocol::Channel<evblcm::reward_reply>> replies_;  // reply_prefix + client_id
  // the same channel for the replies port_receiver_ reads (fed by Receive: it subscribes to nothing)
  std::unique_ptr<protocol::Channel<evblcm::reward_reply>> port_replies_;
  std::unique_ptr<protocol::Channel<evblcm::server_status>> status_;  // the server's max_request_bytes
  std::unique_ptr<PieceSizer> sizer_;                                  // in bytes
  // recycled request memory (client/buffer_pool.h): the rows copied into a request, and the
  // encodings, given back when their pending request is answered
  VectorPool<double> rows_pool_{4};
  VectorPool<float> rows_f32_pool_{4};
  std::shared_ptr<VectorPool<uint8_t>> encoded_pool_ = std::make_shared<VectorPool<uint8_t>>(4);
  std::atomic<int64_t> pieces_{0};
  std::thread pump_;
  std::atomic<std::thread::id> pump_id_{};  // set by the pump thread itself
  std::atomic<bool> running_{true};

  mutable std::mutex mutex_;
  std::condition_variable slot_free_;
  std::map<int64_t, Pending> pending_;
  std::deque<Deferred> deferred_;
  int64_t next_id_ = 1;
  ClientStats stats_;  ///< replies, auth_rejected and malformed decodes are the reply channel's
  uint64_t jitter_state_ = 0;
  /// round-trip estimate (microseconds) for the retransmission timeout; under mutex_
  double srtt_us_ = 0, rttvar_us_ = 0;
  bool has_rtt_ = false;
  /// Under mutex_: the retransmission timeout now.
  std::chrono::milliseconds Rto() const;
};

}  // namespace evb::client
