#include "server/reward_server.h"

#include <cctype>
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

void LogError(const char* kind, const std::string& what) {
  std::fprintf(stderr, "reward_server: event=error kind=%s detail=\"%s\"\n", kind, what.c_str());
}
}  // namespace

RewardServer::RewardServer(lcm::LCM& request_lcm, lcm::LCM& reply_lcm, const ModelStore& models,
                           ServerConfig config)
    : lcm_(request_lcm), reply_lcm_(reply_lcm), models_(models), config_(std::move(config)) {}

RewardServer::~RewardServer() { Stop(); }

bool RewardServer::ValidClientId(const std::string& id) {
  if (id.empty() || id.size() > 40) return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

void RewardServer::Start() {
  subscription_ = lcm_.subscribe(config_.request_channel, &RewardServer::OnRequest, this);
  subscription_->setQueueCapacity(0);  // the admission cap bounds work, not LCM's silent queue
  running_ = true;
  dispatch_ = std::thread([this] {
    // pump: wait for one message, then drain what is queued
    while (running_) {
      if (lcm_.handleTimeout(50) > 0)
        while (running_ && lcm_.handleTimeout(0) > 0) {
        }
    }
  });
}

void RewardServer::Stop() {
  if (!running_.exchange(false)) return;
  if (dispatch_.joinable()) dispatch_.join();
  scoring_.wait();  // drain: every admitted request is answered
  if (subscription_) lcm_.unsubscribe(subscription_);
  subscription_ = nullptr;
}

ServerCounters RewardServer::counters() const {
  return {requests_.load(), rows_.load(), errors_.load(), rejected_.load()};
}

void RewardServer::PublishReply(const evblcm::reward_reply& reply) {
  evblcm::reward_reply stamped = reply;
  stamped.server_utime = NowMicros();
  if (reply_lcm_.publish(config_.reply_prefix + reply.client_id, &stamped) != 0)
    LogError("publish", "reply to " + reply.client_id + " request " + std::to_string(reply.request_id));
}

void RewardServer::OnRequest(const lcm::ReceiveBuffer* buffer, const std::string& /*channel*/) {
  // one try per request: nothing unwinds into LCM's C code
  try {
    ++requests_;
    std::string error;
    auto request = DecodeRequest(buffer->data, buffer->data_size, config_.limits, &error);
    if (!request) {
      ++errors_;
      LogError("decode", error);  // no trustworthy client id: nothing to answer
      return;
    }
    if (!ValidClientId(request->client_id)) {
      ++errors_;
      LogError("client_id", "request " + std::to_string(request->request_id) + " has an unusable client id");
      return;
    }
    Validation v = ValidateRequest(*request, models_, config_.limits);
    if (v.status != Reply::STATUS_OK) {
      ++errors_;
      LogError("invalid", v.error);
      PublishReply(ErrorReply(*request, v.status, v.error));
      return;
    }
    // bounded admission: over the cap, answer at once instead of queueing without bound
    if (in_flight_.fetch_add(1) >= config_.max_in_flight) {
      in_flight_.fetch_sub(1);
      ++rejected_;
      PublishReply(ErrorReply(*request, Reply::STATUS_REJECTED_OVERLOADED,
                       "server has " + std::to_string(config_.max_in_flight) + " requests in flight; retry later"));
      return;
    }
    const auto received = std::chrono::steady_clock::now();
    scoring_.run([this, r = std::move(*request), model = std::move(v.model), received] {
      const auto start = std::chrono::steady_clock::now();
      evblcm::reward_reply reply = ScoreRequest(r, *model);
      const auto end = std::chrono::steady_clock::now();
      reply.queue_us = static_cast<int32_t>(std::chrono::duration_cast<std::chrono::microseconds>(start - received).count());
      reply.compute_us = static_cast<int32_t>(std::chrono::duration_cast<std::chrono::microseconds>(end - start).count());
      if (reply.status == Reply::STATUS_OK) rows_ += reply.rows;
      else ++errors_;
      PublishReply(reply);
      in_flight_.fetch_sub(1);
    });
  } catch (const std::exception& e) {
    ++errors_;
    LogError("internal", e.what());
  }
}

}  // namespace evb::server
