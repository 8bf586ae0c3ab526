#include "client/reward_client.h"

#include <poll.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "client/reply_port.h"
#include "core/base/check.h"
#include "evblcm/reward_reply.hpp"
#include "evblcm/reward_request.hpp"
#include "protocol/message_layouts.h"
#include "protocol/publisher.h"
#include "protocol/udp_buffers.h"

namespace evb::client {

namespace {
using Reply = evblcm::reward_reply;

// the least a piece is cut to: below it per-message costs dominate and loss is not the size's
constexpr int64_t kMinPieceBytes = 16 << 10;

ScoreStatus FromWire(int8_t status) {
  switch (status) {
    case Reply::STATUS_OK:
      return ScoreStatus::kOk;
    case Reply::STATUS_BAD_REQUEST:
      return ScoreStatus::kBadRequest;
    case Reply::STATUS_UNKNOWN_MODEL:
      return ScoreStatus::kUnknownModel;
    case Reply::STATUS_TOO_LARGE:
      return ScoreStatus::kTooLarge;
    case Reply::STATUS_DEADLINE_EXCEEDED:  // the server did not score it in time
      return ScoreStatus::kDeadlineExceeded;
    default:
      return ScoreStatus::kServerError;
  }
}

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// a request's deadline_us at this attempt: the time left to its deadline, at least 1 (0 says none)
int32_t MicrosLeft(std::chrono::steady_clock::time_point deadline) {
  const int64_t left =
      std::chrono::duration_cast<std::chrono::microseconds>(deadline - std::chrono::steady_clock::now())
          .count();
  return static_cast<int32_t>(std::clamp<int64_t>(left, 1, std::numeric_limits<int32_t>::max()));
}

ScoreResult Failure(ScoreStatus status, std::string error) {
  ScoreResult r;
  r.status = status;
  r.error = std::move(error);
  return r;
}

void RunCallback(const RewardClient::Callback& done, ScoreResult result) {
  try {
    done(std::move(result));
  } catch (...) {
    // a caller's callback must not take the client's thread down
  }
}
}  // namespace

const char* ScoreStatusName(ScoreStatus status) {
  switch (status) {
    case ScoreStatus::kOk:
      return "ok";
    case ScoreStatus::kBadRequest:
      return "bad_request";
    case ScoreStatus::kUnknownModel:
      return "unknown_model";
    case ScoreStatus::kTooLarge:
      return "too_large";
    case ScoreStatus::kServerError:
      return "server_error";
    case ScoreStatus::kDeadlineExceeded:
      return "deadline_exceeded";
    case ScoreStatus::kInvalidArgument:
      return "invalid_argument";
    case ScoreStatus::kClosed:
      return "closed";
  }
  return "unknown";
}

RewardClient::RewardClient(ClientConfig config) : config_(std::move(config)) {
  config_.lcm_url = protocol::ResolveLcmUrl(config_.lcm_url);
  if (config_.reply_lcm_url.empty()) config_.reply_lcm_url = protocol::ReplyUrlFor(config_.lcm_url);
  // requests are only sent: the host need not receive the request group's traffic (a shard's
  // group, in the per-host layout: protocol/publisher.h)
  request_publisher_ = protocol::OpenPublisher(config_.lcm_url);
  if (config_.reply_lcm_url == config_.lcm_url && config_.lcm_url.rfind("memq://", 0) == 0) {
    reply_lcm_ = request_publisher_->lcm();  // one in-process bus
  } else {
    reply_lcm_ = std::make_shared<lcm::LCM>(config_.reply_lcm_url);
    EVB_THROW_UNLESS(reply_lcm_->good(), protocol::LcmOpenError(config_.reply_lcm_url) << " for replies");
  }
  // a reply port of this client's own: the reply URL with that port
  const int url_port = protocol::UdpmPort(config_.reply_lcm_url);
  EVB_THROW_UNLESS(config_.reply_port >= ClientConfig::kAutoReplyPort && config_.reply_port <= 65535,
                   "--reply-port must be -1 (a free port), 0 (the reply URL) or a port 1-65535, got "
                       << config_.reply_port);
  reply_port_ = config_.reply_port == ClientConfig::kAutoReplyPort ? (url_port > 0 ? protocol::FreeUdpPort() : 0)
                                                                    : config_.reply_port;
  EVB_THROW_UNLESS(reply_port_ == 0 || url_port > 0,
                   "--reply-port " << reply_port_ << " needs a udpm reply URL, got " << config_.reply_lcm_url);
  if (reply_port_ == url_port && config_.reply_group.empty()) reply_port_ = 0;  // that is the reply URL itself
  if (!config_.reply_group.empty()) {
    EVB_THROW_UNLESS(reply_port_ > 0, "--reply-group " << config_.reply_group
                                                       << " needs a reply port of its own (--reply-port -1 or N) "
                                                          "and a udpm reply URL");
    const std::string problem = protocol::MulticastGroupProblem(config_.reply_group);
    EVB_THROW_UNLESS(problem.empty(), "--reply-group " << problem);
  }
  if (reply_port_ > 0) {
    // read by the pump thread itself (protocol/udpm_receiver.h): no LCM receive thread and pipe
    // between the socket and the reply
    const auto url_of = [this](int port) {
      return protocol::UdpmUrlWith(config_.reply_lcm_url, config_.reply_group, port);
    };
    if (config_.reply_port == ClientConfig::kAutoReplyPort) {
      // the free port found above, then others while one is taken before it is bound
      int first = reply_port_;
      const auto pick = [&first] { return first > 0 ? std::exchange(first, 0) : protocol::FreeUdpPort(); };
      const std::vector<int> avoid = {config_.reply_group.empty() ? url_port : 0,
                                      protocol::UdpmPort(config_.lcm_url)};
      port_receiver_ = OpenReceiverOnFreePort(pick, url_of, avoid, protocol::kMaxMessageBytes, &reply_port_);
    } else {
      port_receiver_ = std::make_unique<protocol::UdpmReceiver>(url_of(reply_port_), protocol::kMaxMessageBytes);
    }
  }
  Start();
}

RewardClient::RewardClient(std::shared_ptr<lcm::LCM> request_lcm, std::shared_ptr<lcm::LCM> reply_lcm,
                           ClientConfig config)
    : config_(std::move(config)), reply_lcm_(std::move(reply_lcm)) {
  EVB_THROW_UNLESS(request_lcm && reply_lcm_, "RewardClient needs two LCM instances (or one twice)");
  request_publisher_ = std::make_shared<protocol::Publisher>(std::move(request_lcm));
  // the given instances decide where replies arrive: no port of its own
  EVB_THROW_UNLESS(config_.reply_port <= 0,
                   "a reply port needs the client to open its URLs (the constructor from a ClientConfig)");
  reply_port_ = 0;
  Start();
}

void RewardClient::Start() {
  if (config_.client_id.empty()) config_.client_id = protocol::MakeClientId("evb");
  EVB_THROW_UNLESS(config_.priority >= 0 && config_.priority <= 2,
                   "--priority must be 0 (bulk), 1 (evaluation) or 2 (interactive), got " << config_.priority);
  EVB_THROW_UNLESS(config_.group.empty() || protocol::ValidClientId(config_.group),
                   "--group '" << config_.group << "' must have 1-40 of [A-Za-z0-9_-]");
  EVB_THROW_UNLESS(protocol::ValidClientId(config_.client_id),
                   "client id '" << config_.client_id << "' must be 1-" << protocol::kMaxClientIdLength
                                 << " of [A-Za-z0-9_-]");
  EVB_THROW_UNLESS(config_.max_in_flight > 0,
                   "max_in_flight must be positive, got " << config_.max_in_flight);
  EVB_THROW_UNLESS(config_.deadline.count() > 0, "the default deadline must be positive");
  EVB_THROW_UNLESS(config_.retry_interval.count() > 0 && config_.max_retry_interval >= config_.retry_interval,
                   "retry interval must be positive and at most the maximum retry interval");
  EVB_THROW_UNLESS(config_.backoff >= 1.0, "backoff must be >= 1, got " << config_.backoff);
  jitter_state_ = std::hash<std::string>{}(config_.client_id) | 1;
  // with a key, requests are sealed and only sealed, fresh, first-seen replies looked at; without
  // one, no sealed reply
  const protocol::ChannelOptions options = protocol::KeyedOptions(config_.auth_key, config_.auth_window);
  requests_ = std::make_unique<protocol::Channel<evblcm::reward_request>>(*request_publisher_,
                                                                          config_.request_channel, options);
  replies_ = std::make_unique<protocol::Channel<evblcm::reward_reply>>(
      *reply_lcm_, config_.reply_prefix + config_.client_id, options);
  // bounded by max_in_flight; LCM's silent drop is worse (capacity 0: unbounded)
  replies_->Subscribe([this](evblcm::reward_reply&& r) { OnReply(std::move(r)); }, {}, 0);
  if (port_receiver_) {
    // the channel opens and decodes what the pump reads off the port (its LCM instance is only
    // the one it would publish on: it publishes nothing and subscribes to nothing)
    port_replies_ = std::make_unique<protocol::Channel<evblcm::reward_reply>>(
        *reply_lcm_, config_.reply_prefix + config_.client_id, options);
    port_replies_->SetHandler([this](evblcm::reward_reply&& r) { OnReply(std::move(r)); });
  }
  // pieces: what the URL's buffer holds until the server's status says what it got
  EVB_THROW_UNLESS(config_.max_request_bytes >= 0,
                   "max_request_bytes must be >= 0, got " << config_.max_request_bytes);
  const int64_t asked = protocol::RequestedRecvBufBytes(config_.lcm_url);
  const int64_t initial = config_.max_request_bytes > 0 ? config_.max_request_bytes
                          : asked > 0                   ? protocol::LargestMessageFor(2 * asked)
                                                        : protocol::LargestMessageFor(2 * protocol::kDefaultRecvBufBytes);
  sizer_ = std::make_unique<PieceSizer>(std::max<int64_t>(initial, kMinPieceBytes), kMinPieceBytes);
  if (config_.max_request_bytes == 0) {
    status_ = std::make_unique<protocol::Channel<evblcm::server_status>>(*reply_lcm_, config_.status_channel, options);
    status_->Subscribe([this](evblcm::server_status&& s) {
      if (s.max_request_bytes > 0) sizer_->SetLimit(std::max<int64_t>(s.max_request_bytes, kMinPieceBytes));
    });
  }
  pump_ = std::thread([this] { Pump(); });
}

RewardClient::~RewardClient() {
  running_ = false;
  if (pump_.joinable()) pump_.join();
  replies_->Unsubscribe();
  if (port_replies_) port_replies_->Unsubscribe();
  std::vector<int64_t> ids;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, p] : pending_) ids.push_back(id);
  }
  for (int64_t id : ids)
    Finish(id, Failure(ScoreStatus::kClosed, "the client was closed before a reply arrived"));
  std::deque<Deferred> deferred;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    deferred.swap(deferred_);
  }
  for (Deferred& d : deferred)
    RunCallback(d.done, Failure(ScoreStatus::kClosed, "the client was closed before the request was sent"));
}

ClientStats RewardClient::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  ClientStats s = stats_;
  // the reply URL's channel and, with a port of its own, that port's
  for (const auto* channel : {replies_.get(), port_replies_.get()}) {
    if (channel == nullptr) continue;
    const protocol::ChannelCounters ch = channel->counters();
    s.replies += ch.received;
    s.auth_rejected += ch.auth_rejected;
    s.malformed_replies += ch.decode_errors;
  }
  s.rto_ms = static_cast<double>(Rto().count());
  s.pieces = pieces_.load();
  s.piece_bytes = sizer_->rows();
  s.piece_shrinks = sizer_->shrinks();
  return s;
}

std::chrono::milliseconds RewardClient::Rto() const {
  if (!has_rtt_) return config_.retry_interval;
  const auto ms = static_cast<int64_t>(std::ceil((srtt_us_ + 4.0 * rttvar_us_) * 1e-3));
  return std::clamp(std::chrono::milliseconds(ms), config_.retry_interval, config_.max_retry_interval);
}

std::chrono::milliseconds RewardClient::NextInterval(std::chrono::milliseconds interval) {
  // xorshift for +-20% jitter: clients that lost the same server do not retry in lockstep
  jitter_state_ ^= jitter_state_ << 13;
  jitter_state_ ^= jitter_state_ >> 7;
  jitter_state_ ^= jitter_state_ << 17;
  const double u = static_cast<double>(jitter_state_ % 1000) / 1000.0;
  const double next = std::min(static_cast<double>(interval.count()) * config_.backoff,
                               static_cast<double>(config_.max_retry_interval.count()));
  return std::chrono::milliseconds(std::max<int64_t>(1, std::llround(next * (0.8 + 0.4 * u))));
}

ScoreResult RewardClient::Score(const std::string& model, RowsRef obs, RowsRef act,
                                std::optional<std::chrono::milliseconds> deadline) {
  return ScoreAsync(model, obs, act, deadline).get();
}

std::future<ScoreResult> RewardClient::ScoreAsync(const std::string& model, RowsRef obs, RowsRef act,
                                                  std::optional<std::chrono::milliseconds> deadline) {
  auto promise = std::make_shared<std::promise<ScoreResult>>();
  auto future = promise->get_future();
  Submit(
      model, obs, act, [promise](ScoreResult r) { promise->set_value(std::move(r)); }, deadline);
  return future;
}

void RewardClient::ScoreAsync(const std::string& model, RowsRef obs, RowsRef act, Callback done,
                              std::optional<std::chrono::milliseconds> deadline) {
  Submit(model, obs, act, std::move(done), deadline);
}

void RewardClient::Submit(const std::string& model, RowsRef obs, RowsRef act, Callback done,
                          std::optional<std::chrono::milliseconds> deadline) {
  const int64_t row_bytes = (config_.float32_rows ? 4 : 8) * std::max<int64_t>(1, obs.cols() + act.cols());
  const int64_t piece_rows = std::max<int64_t>(1, sizer_->rows() / row_bytes);
  // a lost send says the piece did not fit the path while the server was busy
  const auto learn = [this](const ScoreResult& r) {
    if (r.status == ScoreStatus::kOk) sizer_->OnPieceDone(std::max(0, r.attempts - 1 - r.overloaded_replies));
  };
  if (obs.rows() <= piece_rows || obs.rows() != act.rows()) {
    SubmitOne(model, obs, act, [learn, done = std::move(done)](ScoreResult r) {
      learn(r);
      done(std::move(r));
    }, deadline);
    return;
  }
  // pieces, reassembled in order; the first failure is the call's
  struct Gather {
    std::mutex mutex;
    std::vector<ScoreResult> parts;
    std::vector<std::pair<int64_t, int64_t>> ranges;
    size_t left = 0;
    Callback done;
  };
  auto g = std::make_shared<Gather>();
  g->ranges = SplitRows(obs.rows(), piece_rows);
  g->parts.resize(g->ranges.size());
  g->left = g->ranges.size();
  g->done = std::move(done);
  pieces_ += static_cast<int64_t>(g->ranges.size());
  const int64_t n = obs.rows();
  for (size_t k = 0; k < g->ranges.size(); ++k) {
    const auto [b, e] = g->ranges[k];
    SubmitOne(model, obs.middleRows(b, e - b), act.middleRows(b, e - b), [g, k, n, learn](ScoreResult r) {
      learn(r);
      std::unique_lock<std::mutex> lock(g->mutex);
      g->parts[k] = std::move(r);
      if (--g->left > 0) return;
      lock.unlock();
      ScoreResult all;
      for (const ScoreResult& p : g->parts) {
        all.attempts += p.attempts;
        all.overloaded_replies += p.overloaded_replies;
        all.latency_us = std::max(all.latency_us, p.latency_us);
        all.queue_us = std::max(all.queue_us, p.queue_us);
        all.compute_us = std::max(all.compute_us, p.compute_us);
        all.reply_wait_us = std::max(all.reply_wait_us, p.reply_wait_us);
        if (!p.ok() && all.ok()) {
          all.status = p.status;
          all.error = p.error;
        }
      }
      if (all.ok()) {
        all.omega.resize(n);
        all.reward.resize(n);
        for (size_t j = 0; j < g->ranges.size(); ++j) {
          const auto [pb, pe] = g->ranges[j];
          all.omega.segment(pb, pe - pb) = g->parts[j].omega;
          all.reward.segment(pb, pe - pb) = g->parts[j].reward;
        }
      }
      g->done(std::move(all));
    }, deadline);
  }
}

void RewardClient::SubmitOne(const std::string& model, RowsRef obs, RowsRef act, Callback done,
                             std::optional<std::chrono::milliseconds> deadline) {
  const auto start = Clock::now();
  const auto budget = deadline.value_or(config_.deadline);
  // refuse locally what the server would refuse anyway
  std::string problem;
  if (model.empty())
    problem = "no model name";
  else if (obs.rows() != act.rows())
    problem = "obs has " + std::to_string(obs.rows()) + " rows but act has " + std::to_string(act.rows());
  else if (obs.cols() == 0 || act.cols() == 0)
    problem = "obs and act need at least one column each";
  else if (!obs.allFinite() || !act.allFinite())
    problem = "obs or act holds a non-finite value";
  else if (config_.float32_rows && (obs.cwiseAbs().maxCoeff() > std::numeric_limits<float>::max() ||
                                     act.cwiseAbs().maxCoeff() > std::numeric_limits<float>::max()))
    problem = "obs or act holds a value beyond float32's range: send these rows without --float32-rows";
  else if (budget.count() <= 0)
    problem = "the deadline must be positive";
  else if (obs.rows() > std::numeric_limits<int32_t>::max() / std::max<Eigen::Index>(obs.cols(), act.cols()))
    problem = "too many rows for one request";
  if (!problem.empty()) {
    RunCallback(done, Failure(ScoreStatus::kInvalidArgument, problem));
    return;
  }

  // the request, encoded once: a retry resends the same bytes under the same id, restamped
  evblcm::reward_request r;
  r.client_id = config_.client_id;
  r.model = model;
  r.rows = static_cast<int32_t>(obs.rows());
  r.obs_dim = static_cast<int32_t>(obs.cols());
  r.act_dim = static_cast<int32_t>(act.cols());
  // (in recycled memory: client/buffer_pool.h says why)
  if (config_.float32_rows) {
    r.obs_f32 = rows_f32_pool_.Take();
    r.act_f32 = rows_f32_pool_.Take();
    r.obs_f32.resize(static_cast<size_t>(obs.size()));
    r.act_f32.resize(static_cast<size_t>(act.size()));
    Eigen::Map<RowMatrixF>(r.obs_f32.data(), obs.rows(), obs.cols()) = obs.cast<float>();
    Eigen::Map<RowMatrixF>(r.act_f32.data(), act.rows(), act.cols()) = act.cast<float>();
  } else {
    r.obs = rows_pool_.Take();
    r.act = rows_pool_.Take();
    r.obs.assign(obs.data(), obs.data() + obs.size());
    r.act.assign(act.data(), act.data() + act.size());
  }
  r.obs_len = static_cast<int32_t>(r.obs.size());
  r.act_len = static_cast<int32_t>(r.act.size());
  r.obs_f32_len = static_cast<int32_t>(r.obs_f32.size());
  r.act_f32_len = static_cast<int32_t>(r.act_f32.size());
  r.priority = static_cast<int8_t>(config_.priority);
  r.group = config_.group;
  r.reply_port = reply_port_;
  r.reply_group = reply_port_ > 0 ? config_.reply_group : "";

  std::unique_lock<std::mutex> lock(mutex_);
  const auto deadline_at = start + budget;
  // from a callback, on the client's own thread: waiting for a slot would block the thread that
  // frees them, so the request waits in line instead (sent by SendDeferred)
  if (std::this_thread::get_id() == pump_id_.load() && running_ &&
      (!deferred_.empty() || static_cast<int>(pending_.size()) >= config_.max_in_flight)) {
    deferred_.push_back(Deferred{std::move(r), deadline_at, std::move(done)});
    return;
  }
  if (!slot_free_.wait_until(lock, deadline_at, [&] {
        return !running_ || static_cast<int>(pending_.size()) < config_.max_in_flight;
      })) {
    ++stats_.deadline_exceeded;
    lock.unlock();
    RunCallback(done, Failure(ScoreStatus::kDeadlineExceeded,
                              "no in-flight slot freed within the deadline (" +
                                  std::to_string(config_.max_in_flight) + " requests pending)"));
    return;
  }
  if (!running_) {
    lock.unlock();
    RunCallback(done, Failure(ScoreStatus::kClosed, "the client is closing"));
    return;
  }
  const auto encoded = SendLocked(&r, deadline_at, std::move(done));
  lock.unlock();
  Publish(*encoded);  // outside the lock: a large message must not stall the reply thread
  // the rows are in the encoding now
  rows_pool_.Give(std::move(r.obs));
  rows_pool_.Give(std::move(r.act));
  rows_f32_pool_.Give(std::move(r.obs_f32));
  rows_f32_pool_.Give(std::move(r.act_f32));
}

std::shared_ptr<const std::vector<uint8_t>> RewardClient::SendLocked(evblcm::reward_request* r,
                                                                     Clock::time_point deadline, Callback done) {
  const int64_t id = next_id_++;
  r->request_id = id;
  r->send_utime = NowMicros();
  r->deadline_us = MicrosLeft(deadline);  // less than the budget if the request waited for a slot
  std::vector<uint8_t> bytes = encoded_pool_->Take();
  bytes.resize(static_cast<size_t>(r->getEncodedSize()));
  r->encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  // back to the pool once the request is answered and no resend holds it
  std::shared_ptr<const std::vector<uint8_t>> encoded = ShareFromPool(std::move(bytes), encoded_pool_);
  Pending& p = pending_[id];
  p.encoded = encoded;
  p.rows = r->rows;
  p.first_send = Clock::now();
  p.deadline = deadline;
  p.interval = Rto();
  p.next_send = p.first_send + p.interval;
  p.attempts = 1;
  p.done = std::move(done);
  ++stats_.sent;
  return encoded;
}

void RewardClient::SendDeferred(Clock::time_point now) {
  std::vector<std::shared_ptr<const std::vector<uint8_t>>> send;
  std::vector<Callback> late;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    while (!deferred_.empty()) {
      Deferred& d = deferred_.front();
      if (now >= d.deadline) {
        late.push_back(std::move(d.done));
      } else if (static_cast<int>(pending_.size()) < config_.max_in_flight) {
        send.push_back(SendLocked(&d.request, d.deadline, std::move(d.done)));
      } else {
        break;  // in order: the rest waits for a slot
      }
      deferred_.pop_front();
    }
    stats_.deadline_exceeded += static_cast<int64_t>(late.size());
  }
  for (const auto& bytes : send) Publish(*bytes);
  for (Callback& done : late)
    RunCallback(done, Failure(ScoreStatus::kDeadlineExceeded,
                              "no in-flight slot freed within the deadline (" +
                                  std::to_string(config_.max_in_flight) + " requests pending)"));
}

void RewardClient::Resend(const std::vector<uint8_t>& encoded, Clock::time_point deadline) {
  // a copy with this attempt's send time and time left, at the offsets the request's layout gives
  std::vector<uint8_t> bytes = encoded;
  if (protocol::LcmPatchScalar<&evblcm::reward_request::send_utime>(&bytes, NowMicros()) &&
      protocol::LcmPatchScalar<&evblcm::reward_request::deadline_us>(&bytes, MicrosLeft(deadline)))
    Publish(bytes);
}

void RewardClient::Publish(const std::vector<uint8_t>& encoded) {
  // a failed publish is a lost request: the retry timer covers it
  requests_->PublishEncoded(encoded);
}

void RewardClient::Pump() {
  pump_id_ = std::this_thread::get_id();
  while (running_) {
    if (!port_receiver_) {
      reply_lcm_->handleTimeout(5);
    } else {
      // both: the own port (replies, read here: every datagram queued, many a system call) and
      // the reply URL (status, replies sent there instead)
      pollfd fds[2] = {{port_receiver_->fd(), POLLIN, 0}, {reply_lcm_->getFileno(), POLLIN, 0}};
      if (::poll(fds, 2, 5) > 0) {
        if (fds[0].revents & POLLIN)
          port_receiver_->Drain([this](std::string_view channel, const uint8_t* data, size_t size) {
            if (channel == port_replies_->name()) port_replies_->Receive(data, size);
          });
        if (fds[1].revents & POLLIN) reply_lcm_->handle();
      }
    }
    const auto now = Clock::now();
    RunTimers(now);
    SendDeferred(now);
  }
}

void RewardClient::RunTimers(Clock::time_point now) {
  std::vector<std::pair<std::shared_ptr<const std::vector<uint8_t>>, Clock::time_point>> resend;
  std::vector<std::pair<int64_t, ScoreResult>> expired;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, p] : pending_) {
      if (now >= p.deadline) {
        std::string why = "no reply within the deadline after " + std::to_string(p.attempts) + " attempt" +
                          (p.attempts == 1 ? "" : "s");
        if (!p.last_problem.empty()) why += "; last problem: " + p.last_problem;
        ScoreResult r = Failure(ScoreStatus::kDeadlineExceeded, why);
        r.attempts = p.attempts;
        r.overloaded_replies = p.overloaded;
        r.latency_us = std::chrono::duration<double, std::micro>(now - p.first_send).count();
        expired.emplace_back(id, std::move(r));
      } else if (now >= p.next_send) {
        ++p.attempts;
        ++stats_.resent;
        p.interval = NextInterval(p.interval);
        p.next_send = now + p.interval;
        resend.emplace_back(p.encoded, p.deadline);
      }
    }
    stats_.deadline_exceeded += static_cast<int64_t>(expired.size());
  }
  for (const auto& [bytes, deadline] : resend) Resend(*bytes, deadline);
  for (auto& [id, r] : expired) Finish(id, std::move(r));
}

void RewardClient::Finish(int64_t id, ScoreResult result) {
  Callback done;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = pending_.find(id);
    if (it == pending_.end()) return;
    done = std::move(it->second.done);
    pending_.erase(it);
  }
  slot_free_.notify_one();
  RunCallback(done, std::move(result));
}

void RewardClient::OnReply(evblcm::reward_reply&& reply) {
  // on the client's thread, inside the reply channel's guard (a reply it cannot handle is a lost
  // reply: the retry timer covers it)
  std::unique_lock<std::mutex> lock(mutex_);
  auto it = pending_.find(reply.request_id);
  if (it == pending_.end() || reply.client_id != config_.client_id) {
    ++stats_.stale_replies;  // a duplicate, or late for a request already finished
    return;
  }
  Pending& p = it->second;
  const auto now = Clock::now();
  // the round trip of the attempt this reply answers (its send time comes back echoed), so
  // retried requests time the path too; a reply to an older attempt gives a larger sample
  const double sample = static_cast<double>(NowMicros() - reply.request_send_utime);
  if (reply.request_send_utime > 0 && sample >= 0 && sample < 3.6e9) {
    if (!has_rtt_) {
      srtt_us_ = sample;
      rttvar_us_ = sample / 2;
      has_rtt_ = true;
    } else {
      rttvar_us_ = 0.75 * rttvar_us_ + 0.25 * std::abs(srtt_us_ - sample);
      srtt_us_ = 0.875 * srtt_us_ + 0.125 * sample;
    }
  }
  if (reply.status == Reply::STATUS_REJECTED_OVERLOADED) {
    // ride it out: back off and resend, within the deadline
    ++stats_.overloaded;
    ++p.overloaded;
    p.last_problem = "server overloaded: " + reply.error;
    p.interval = NextInterval(p.interval);
    p.next_send = now + p.interval;
    return;
  }
  ScoreResult result;
  result.attempts = p.attempts;
  result.overloaded_replies = p.overloaded;
  result.latency_us = std::chrono::duration<double, std::micro>(now - p.first_send).count();
  result.queue_us = reply.queue_us;
  result.compute_us = reply.compute_us;
  // read off the own port, the receiver knows when the reply arrived (0 outside its Drain: a reply
  // through the shared reply URL)
  const int64_t arrival_ns = port_receiver_ ? port_receiver_->arrival_unix_ns() : 0;
  if (arrival_ns != 0)
    result.reply_wait_us =
        static_cast<double>(protocol::SocketWaitNanos(arrival_ns, protocol::UnixNanosNow())) * 1e-3;
  if (reply.status == Reply::STATUS_OK) {
    if (reply.rows != p.rows || reply.omega.size() != static_cast<size_t>(p.rows) ||
        reply.reward.size() != static_cast<size_t>(p.rows)) {
      // never hand out a mismatched result: treat it as lost, the retry may get a good one
      ++stats_.malformed_replies;
      p.last_problem = "a reply carried " + std::to_string(reply.rows) + " rows for a request of " +
                       std::to_string(p.rows);
      return;
    }
    result.omega = Eigen::Map<const Vector>(reply.omega.data(), p.rows);
    result.reward = Eigen::Map<const Vector>(reply.reward.data(), p.rows);
  } else {
    result.status = FromWire(reply.status);
    result.error = reply.error.empty() ? "server status " + std::to_string(reply.status) : reply.error;
  }
  const int64_t id = reply.request_id;
  lock.unlock();
  Finish(id, std::move(result));
}

}  // namespace evb::client
