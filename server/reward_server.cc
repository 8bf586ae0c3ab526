#include "server/reward_server.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>

namespace evb::server {

namespace {
using Reply = evblcm::reward_reply;

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// one line per error; past the first 50 of a kind only every 1000th, so a flood of garbage
// cannot flood the log (the status message counts them all)
void LogError(const char* kind, int64_t count, const std::string& what) {
  if (count > 50 && count % 1000 != 0) return;
  std::fprintf(stderr, "reward_server: event=error kind=%s count=%lld detail=\"%s\"\n", kind,
               static_cast<long long>(count), what.c_str());
}

std::string DefaultServerId() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return std::string(host) + ":" + std::to_string(getpid());
}
}  // namespace

RewardServer::RewardServer(lcm::LCM& request_lcm, lcm::LCM& reply_lcm, const ModelStore& models,
                           ServerConfig config)
    : lcm_(request_lcm),
      reply_lcm_(reply_lcm),
      models_(models),
      config_(std::move(config)),
      batcher_(config_.batching,
               [this](Reply& reply, const Batcher::Item& item, int) { OnReply(reply, item); }) {
  if (config_.server_id.empty()) config_.server_id = DefaultServerId();
  if (config_.auth_key) {
    sealer_ = std::make_unique<protocol::AuthSealer>(*config_.auth_key);
    verifier_ = std::make_unique<protocol::AuthVerifier>(*config_.auth_key, config_.auth_window);
  }
}

RewardServer::~RewardServer() { Stop(); }

void RewardServer::Start() {
  start_utime_ = NowMicros();
  batcher_.Start();
  subscription_ = lcm_.subscribe(config_.request_channel, &RewardServer::OnRequest, this);
  subscription_->setQueueCapacity(0);  // the admission bounds limit work, not LCM's silent queue
  running_ = true;
  dispatch_ = std::thread([this] {
    // pump: wait for one message, then drain what is queued
    while (running_) {
      if (lcm_.handleTimeout(50) > 0)
        while (running_ && lcm_.handleTimeout(0) > 0) {
        }
    }
  });
  PublishStatus(false);
  status_ = std::thread([this] { StatusLoop(); });
}

void RewardServer::Stop() {
  if (!running_.exchange(false)) return;
  if (dispatch_.joinable()) dispatch_.join();
  batcher_.Stop();                                      // drain: every admitted request is answered
  { std::lock_guard<std::mutex> lock(status_mutex_); }  // the status loop is waiting or will see running_
  status_cv_.notify_all();
  if (status_.joinable()) status_.join();
  PublishStatus(true);
  if (subscription_) lcm_.unsubscribe(subscription_);
  subscription_ = nullptr;
}

ServerCounters RewardServer::counters() const {
  ServerCounters c;
  c.requests = requests_;
  c.replies_ok = replies_ok_;
  c.rows = rows_;
  c.batches = batcher_.batches();
  c.rejected_overloaded = rejected_;
  c.duplicate_requests = duplicates_;
  c.decode_errors = decode_errors_;
  c.client_id_errors = client_id_errors_;
  c.bad_request = bad_request_;
  c.unknown_model = unknown_model_;
  c.too_large = too_large_;
  c.internal_errors = internal_errors_;
  c.publish_errors = publish_errors_;
  c.auth_rejected = auth_rejected_;
  return c;
}

evblcm::server_status RewardServer::Status(bool stopping) const {
  evblcm::server_status s;
  s.utime = NowMicros();
  s.server_id = config_.server_id;
  s.start_utime = start_utime_;
  s.stopping = stopping ? 1 : 0;
  for (const auto& held : models_.Snapshot()) {
    evblcm::model_info m;
    m.name = held.name;
    m.estimator = held.model->estimator().kind();
    m.obs_dim = held.model->info().obs_dim;
    m.act_dim = held.model->info().act_dim;
    m.tau = held.model->transform().tau;
    m.power = held.model->transform().power;
    m.loads = held.loads;
    s.models.push_back(std::move(m));
  }
  s.num_models = static_cast<int32_t>(s.models.size());
  const ServerCounters c = counters();
  s.requests = c.requests;
  s.replies_ok = c.replies_ok;
  s.rows = c.rows;
  s.batches = c.batches;
  s.rejected_overloaded = c.rejected_overloaded;
  s.duplicate_requests = c.duplicate_requests;
  s.decode_errors = c.decode_errors;
  s.client_id_errors = c.client_id_errors;
  s.bad_request = c.bad_request;
  s.unknown_model = c.unknown_model;
  s.too_large = c.too_large;
  s.internal_errors = c.internal_errors;
  s.publish_errors = c.publish_errors;
  s.auth_rejected = c.auth_rejected;
  s.auth_key_id = config_.auth_key ? config_.auth_key->IdHex() : "";
  s.queue_depth = batcher_.depth();
  s.in_flight = in_flight_;
  s.max_in_flight = config_.max_in_flight;
  const LatencySummary l = latency_.Summary();
  s.latency_window = l.count;
  s.latency_p50_us = l.p50;
  s.latency_p90_us = l.p90;
  s.latency_p99_us = l.p99;
  s.latency_max_us = l.max;
  s.mean_batch_rows = c.batches > 0 ? static_cast<double>(c.rows) / static_cast<double>(c.batches) : 0.0;
  return s;
}

void RewardServer::PublishStatus(bool stopping) {
  try {
    const evblcm::server_status s = Status(stopping);
    if (reply_lcm_.publish(config_.status_channel, &s) != 0)
      LogError("publish", ++publish_errors_, "status on " + config_.status_channel);
  } catch (const std::exception& e) {
    LogError("internal", ++internal_errors_, std::string("status: ") + e.what());
  }
}

void RewardServer::StatusLoop() {
  if (config_.status_period_ms <= 0) return;
  std::unique_lock<std::mutex> lock(status_mutex_);
  while (running_) {
    status_cv_.wait_for(lock, std::chrono::milliseconds(config_.status_period_ms));
    if (running_) PublishStatus(false);
  }
}

void RewardServer::PublishReply(Reply& reply) {
  reply.server_utime = NowMicros();
  int rc = 0;
  if (sealer_) {
    std::vector<uint8_t> bytes(static_cast<size_t>(reply.getEncodedSize()));
    reply.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    const std::vector<uint8_t> sealed = sealer_->Seal(bytes.data(), bytes.size(), protocol::AuthNowMicros());
    rc = reply_lcm_.publish(config_.reply_prefix + reply.client_id, sealed.data(),
                            static_cast<unsigned int>(sealed.size()));
  } else {
    rc = reply_lcm_.publish(config_.reply_prefix + reply.client_id, &reply);
  }
  if (rc != 0)
    LogError("publish", ++publish_errors_,
             "reply to " + reply.client_id + " request " + std::to_string(reply.request_id));
}

void RewardServer::OnReply(Reply& reply, const Batcher::Item& item) {
  // runs on a batcher worker. The admission slot and the request id are released before the
  // reply goes out: a retry that arrives after the reply is scored again (the reply may be lost)
  {
    std::lock_guard<std::mutex> lock(ids_mutex_);
    in_flight_ids_.erase({item.request.client_id, item.request.request_id});
  }
  queued_rows_ -= item.request.rows;
  in_flight_.fetch_sub(1);
  try {
    if (reply.status == Reply::STATUS_OK) {
      ++replies_ok_;
      rows_ += reply.rows;
    } else {
      LogError("internal", ++internal_errors_, reply.error);
    }
    PublishReply(reply);
    latency_.Record(std::chrono::duration<double, std::micro>(Batcher::Clock::now() - item.received).count());
  } catch (const std::exception& e) {
    LogError("internal", ++internal_errors_, e.what());
  }
}

void RewardServer::Admit(evblcm::reward_request request, std::shared_ptr<const RewardModel> model) {
  // a client's retry of a request still queued or scoring: it will be answered once
  {
    std::lock_guard<std::mutex> lock(ids_mutex_);
    if (!in_flight_ids_.insert({request.client_id, request.request_id}).second) {
      ++duplicates_;
      return;
    }
  }
  // bounded admission: over either cap, answer at once instead of queueing without bound
  const int rows = request.rows;
  const bool over_requests = in_flight_.fetch_add(1) >= config_.max_in_flight;
  const bool over_rows = queued_rows_.fetch_add(rows) + rows > config_.max_queued_rows;
  if (over_requests || over_rows) {
    in_flight_.fetch_sub(1);
    queued_rows_ -= rows;
    {
      std::lock_guard<std::mutex> lock(ids_mutex_);
      in_flight_ids_.erase({request.client_id, request.request_id});
    }
    ++rejected_;
    Reply reply = ErrorReply(
        request, Reply::STATUS_REJECTED_OVERLOADED,
        over_requests
            ? "server has " + std::to_string(config_.max_in_flight) + " requests in flight; retry later"
            : "server has its cap of " + std::to_string(config_.max_queued_rows) +
                  " rows queued; retry later");
    PublishReply(reply);
    return;
  }
  batcher_.Submit(Batcher::Item{std::move(request), std::move(model), Batcher::Clock::now()});
}

void RewardServer::OnRequest(const lcm::ReceiveBuffer* buffer, const std::string& /*channel*/) {
  // one try per request: nothing unwinds into LCM's C code
  try {
    ++requests_;
    const auto* bytes = static_cast<const uint8_t*>(buffer->data);
    size_t size = buffer->data_size;
    if (const protocol::AuthError a = protocol::OpenIfKeyed(verifier_.get(), &bytes, &size);
        a != protocol::AuthError::kNone) {
      LogError("auth", ++auth_rejected_,
               std::string("request refused: ") + protocol::AuthErrorName(a) + " (" +
                   std::to_string(buffer->data_size) + " bytes); no reply" + protocol::AuthErrorHint(a));
      return;
    }
    std::string error;
    auto request = DecodeRequest(bytes, static_cast<int64_t>(size), config_.limits, &error);
    if (!request) {
      LogError("decode", ++decode_errors_, error);  // no trustworthy client id: nothing to answer
      return;
    }
    if (!protocol::ValidClientId(request->client_id)) {
      LogError("client_id", ++client_id_errors_,
               "request " + std::to_string(request->request_id) + " has an unusable client id");
      return;
    }
    Validation v = ValidateRequest(*request, models_, config_.limits);
    if (v.status != Reply::STATUS_OK) {
      const char* kind = v.status == Reply::STATUS_UNKNOWN_MODEL ? "unknown_model"
                         : v.status == Reply::STATUS_TOO_LARGE   ? "too_large"
                                                                 : "bad_request";
      std::atomic<int64_t>& counter = v.status == Reply::STATUS_UNKNOWN_MODEL ? unknown_model_
                                      : v.status == Reply::STATUS_TOO_LARGE   ? too_large_
                                                                              : bad_request_;
      LogError(kind, ++counter,
               request->client_id + " request " + std::to_string(request->request_id) + ": " + v.error);
      Reply reply = ErrorReply(*request, v.status, v.error);
      PublishReply(reply);
      return;
    }
    Admit(std::move(*request), std::move(v.model));
  } catch (const std::exception& e) {
    LogError("internal", ++internal_errors_, e.what());
  }
}

}  // namespace evb::server
