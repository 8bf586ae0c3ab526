#include "server/reward_server.h"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <iostream>

#include "protocol/udp_buffers.h"
#include "server/log_line.h"
#include "server/thread_priority.h"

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
  LogLine(std::cerr) << "reward_server: event=error kind=" << kind << " count=" << count << " detail=\""
                     << what << "\"";
}

// the batcher's settings with the server's admission bounds (ServerConfig keeps them at the top
// level, where --max-in-flight and --max-queued-rows set them)
BatchingConfig BatchingOf(const ServerConfig& c) {
  BatchingConfig b = c.batching;
  b.scheduling.max_in_flight = c.max_in_flight;
  b.scheduling.max_rows = c.max_queued_rows;
  return b;
}

// when a request stops being worth scoring: deadline_us after its send time, less the transit
// the two clocks agree on (a send time in the future or older than the deadline counts as no
// transit: the deadline then runs from receipt)
Batcher::Clock::time_point DeadlineOf(const evblcm::reward_request& r, Batcher::Clock::time_point received,
                                      int64_t now_utime) {
  if (r.deadline_us <= 0) return Batcher::Clock::time_point::max();
  int64_t transit = now_utime - r.send_utime;
  if (transit < 0 || transit > r.deadline_us) transit = 0;
  return received + std::chrono::microseconds(r.deadline_us - transit);
}

// how long a datagram the kernel received at arrival_ns (CLOCK_REALTIME) has waited in the
// socket at now_ns (protocol::SocketWaitNanos: zero when unknown or implausible)
Batcher::Clock::duration SocketWait(int64_t arrival_ns, int64_t now_ns) {
  return std::chrono::duration_cast<Batcher::Clock::duration>(
      std::chrono::nanoseconds(protocol::SocketWaitNanos(arrival_ns, now_ns)));
}

std::string DefaultServerId() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return std::string(host) + ":" + std::to_string(getpid());
}
}  // namespace

RewardServer::RewardServer(lcm::LCM& request_lcm, lcm::LCM& reply_lcm, const ModelStore& models,
                           ServerConfig config)
    : RewardServer(
          request_lcm,
          std::make_shared<protocol::Publisher>(std::shared_ptr<lcm::LCM>(&reply_lcm, [](lcm::LCM*) {})),
          models, std::move(config)) {}

RewardServer::RewardServer(lcm::LCM& request_lcm, std::shared_ptr<protocol::Publisher> reply_publisher,
                           const ModelStore& models, ServerConfig config)
    : lcm_(request_lcm),
      models_(models),
      config_(std::move(config)),
      batcher_(BatchingOf(config_),
               [this](Reply& reply, const Batcher::Item& item, int) { OnReply(reply, item); }),
      requests_(request_lcm, config_.request_channel,
                protocol::KeyedOptions(config_.auth_key, config_.auth_window, config_.limits.max_bytes)),
      reply_publisher_(std::move(reply_publisher)),
      replies_(*reply_publisher_, config_.reply_url,
               protocol::KeyedOptions(config_.auth_key, config_.auth_window), config_.max_reply_ports),
      status_channel_(*reply_publisher_, config_.status_channel,
                      protocol::KeyedOptions(config_.auth_key, config_.auth_window)) {
  if (config_.server_id.empty()) config_.server_id = DefaultServerId();
  request_port_ = protocol::UdpmPort(config_.request_url);
}

int64_t RewardServer::Count(int64_t ServerCounters::*counter) {
  return ++std::atomic_ref<int64_t>(counts_.*counter);
}

RewardServer::~RewardServer() { Stop(); }

void RewardServer::Start() {
  start_utime_ = NowMicros();
  batcher_.Start();
  auto on_request = [this](evblcm::reward_request&& r) { OnRequest(std::move(r)); };
  auto on_reject = [this](const protocol::Rejection& r) { OnRejected(r); };
  if (config_.direct_receive) {
    // the socket read by the dispatch thread itself; a sealed request is a little larger than its
    // encoding, so reassembly allows a margin over the decoder's cap
    receiver_ = std::make_unique<protocol::UdpmReceiver>(config_.request_url,
                                                         static_cast<size_t>(config_.limits.max_bytes) + 4096);
    requests_.SetHandler(on_request, on_reject);
  } else {
    // the admission bounds limit work, not LCM's silent queue (capacity 0: unbounded)
    requests_.Subscribe(on_request, on_reject, 0);
  }
  running_ = true;
  dispatch_ = std::thread([this] {
    NameThisThread("evb-dispatch");
    if (receiver_) {
      // wait for datagrams, then read every one queued (recvmmsg batches) and handle each whole
      // request on this thread
      const auto deliver = [this](std::string_view channel, const uint8_t* data, size_t size) {
        if (channel != config_.request_channel) return;
        requests_.Receive(data, size);
      };
      while (running_) {
        pollfd p{receiver_->fd(), POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        receiver_->Drain(deliver);
        // what the read admitted: scored here when it is all there is and small, else handed over
        batcher_.Flush();
        const protocol::LcmReassembler::Counters& rc = receiver_->counters();
        rx_malformed_.store(rc.malformed, std::memory_order_relaxed);
        rx_too_large_.store(rc.too_large, std::memory_order_relaxed);
        rx_abandoned_.store(rc.abandoned, std::memory_order_relaxed);
      }
      return;
    }
    // pump: wait for one message, then drain what is queued
    while (running_) {
      if (lcm_.handleTimeout(50) > 0) {
        while (running_ && lcm_.handleTimeout(0) > 0) {
        }
        batcher_.Flush();
      }
    }
  });
  PublishStatus(false);
  status_ = std::thread([this] {
    NameThisThread("evb-status");
    LowerThisServerThread(kStatusNice, "evb-status");
    StatusLoop();
  });
}

void RewardServer::Stop() {
  if (!running_.exchange(false)) return;
  if (dispatch_.joinable()) dispatch_.join();
  batcher_.Stop();                                      // drain: every admitted request is answered
  { std::lock_guard<std::mutex> lock(status_mutex_); }  // the status loop is waiting or will see running_
  status_cv_.notify_all();
  if (status_.joinable()) status_.join();
  PublishStatus(true);
  requests_.Unsubscribe();
}

ServerCounters RewardServer::counters() const {
  ServerCounters c;
  for (const protocol::ServerCounterField& f : protocol::kServerCounterFields)
    c.*f.value = std::atomic_ref<int64_t>(const_cast<int64_t&>(counts_.*f.value)).load();
  // the counters kept elsewhere
  const protocol::ChannelCounters ch = requests_.counters();
  c.requests = ch.received;
  c.decode_errors = ch.decode_errors;
  c.auth_rejected = ch.auth_rejected;
  c.batches = batcher_.batches();
  return c;
}

evblcm::server_status RewardServer::Status(bool stopping) const {
  evblcm::server_status s{};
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
    m.precision = PrecisionName(held.model->precision());
    s.models.push_back(std::move(m));
  }
  s.num_models = static_cast<int32_t>(s.models.size());
  const ServerCounters c = counters();
  protocol::CopyCounters(c, &s);
  s.auth_key_id = config_.auth_key ? config_.auth_key->IdHex() : "";
  s.queue_depth = batcher_.depth();
  s.in_flight = batcher_.in_flight();
  s.max_in_flight = config_.max_in_flight;
  const LatencySummary l = latency_.Summary();
  s.latency_window = l.count;
  s.latency_p50_us = l.p50;
  s.latency_p90_us = l.p90;
  s.latency_p99_us = l.p99;
  s.latency_max_us = l.max;
  s.mean_batch_rows = c.batches > 0 ? static_cast<double>(c.rows) / static_cast<double>(c.batches) : 0.0;
  s.protocol_version = kProtocolVersion;
  s.recv_buf_bytes = recv_buf_bytes_.load();
  s.max_request_bytes = max_request_bytes_.load();
  // the clients (or groups), those with the most requests first, at most kStatusTenants
  std::vector<std::pair<std::string, TenantCounters>> tenants;
  for (const auto& [name, t] : batcher_.tenants()) tenants.emplace_back(name, t);
  std::sort(tenants.begin(), tenants.end(),
            [](const auto& a, const auto& b) { return a.second.requests > b.second.requests; });
  if (tenants.size() > kStatusTenants) tenants.resize(kStatusTenants);
  std::vector<std::string> names;
  for (const auto& [name, t] : tenants) names.push_back(name);
  const std::vector<std::shared_ptr<const LatencyWindow>> windows = TenantWindows(names);
  for (size_t i = 0; i < tenants.size(); ++i) {
    const auto& [name, t] = tenants[i];
    evblcm::tenant_status ts;
    ts.name = name;
    ts.requests = t.requests;
    ts.rows = t.rows;
    ts.rejected = t.rejected;
    ts.deadline_expired = t.expired;
    ts.in_flight = t.in_flight;
    const LatencySummary tl = windows[i] ? windows[i]->Summary() : LatencySummary{};
    ts.latency_p50_us = tl.p50;
    ts.latency_p99_us = tl.p99;
    s.tenants.push_back(std::move(ts));
  }
  s.num_tenants = static_cast<int32_t>(s.tenants.size());
  return s;
}

void RewardServer::RecordTenantLatency(const std::string& tenant, double us) {
  std::lock_guard<std::mutex> lock(tenant_mutex_);
  auto& w = tenant_latency_[tenant];
  if (!w) {
    w = std::make_shared<LatencyWindow>(kTenantLatencyWindow);
    // bounded like the scheduler's table: beyond the cap another window is forgotten (the
    // first by name; never the one just made, which `w` refers to; a status still holding a
    // forgotten one keeps it alive)
    if (tenant_latency_.size() > kMaxTenantWindows) {
      auto victim = tenant_latency_.begin();
      if (victim->first == tenant) ++victim;
      tenant_latency_.erase(victim);
    }
  }
  w->Record(us);
}

std::vector<std::shared_ptr<const LatencyWindow>> RewardServer::TenantWindows(
    const std::vector<std::string>& tenants) const {
  std::vector<std::shared_ptr<const LatencyWindow>> out;
  out.reserve(tenants.size());
  std::lock_guard<std::mutex> lock(tenant_mutex_);
  for (const std::string& t : tenants) {
    auto it = tenant_latency_.find(t);
    out.push_back(it == tenant_latency_.end() ? nullptr : it->second);
  }
  return out;
}

void RewardServer::SetReceiveBuffer(int64_t so_rcvbuf, int64_t max_request_bytes) {
  recv_buf_bytes_ = so_rcvbuf;
  max_request_bytes_ = max_request_bytes;
}

MetricsSnapshot RewardServer::Metrics() const {
  MetricsSnapshot m;
  const ServerCounters c = counters();
  for (const protocol::ServerCounterField& f : protocol::kServerCounterFields)
    m.counters.push_back({f.name, f.description, static_cast<double>(c.*f.value)});
  m.counters.push_back({"express_batches", "Score calls of the express lane (whole small requests, next in the fair queue)",
                        static_cast<double>(batcher_.express_batches())});
  m.counters.push_back({"inline_batches",
                        "Score calls of the receive thread itself (all that one read brought, small, nothing else queued)",
                        static_cast<double>(batcher_.inline_batches())});
  // datagrams the direct receiver dropped before decoding (0 with --request-receiver lcm: LCM
  // drops them uncounted)
  m.counters.push_back({"receiver_malformed_datagrams",
                        "datagrams on the request socket that are not LCM's or contradict their message, dropped",
                        static_cast<double>(rx_malformed_.load())});
  m.counters.push_back({"receiver_too_large_messages",
                        "messages on the request socket larger than the largest request, dropped unassembled",
                        static_cast<double>(rx_too_large_.load())});
  m.counters.push_back({"receiver_abandoned_messages",
                        "fragmented messages dropped unfinished (a newer one from the sender, or evicted)",
                        static_cast<double>(rx_abandoned_.load())});
  m.gauges.push_back({"queue_depth", "admitted requests with rows not yet taken by a batch",
                      static_cast<double>(batcher_.depth())});
  m.gauges.push_back({"in_flight", "admitted requests not yet answered", static_cast<double>(batcher_.in_flight())});
  m.gauges.push_back({"in_flight_rows", "rows of those requests", static_cast<double>(batcher_.in_flight_rows())});
  m.gauges.push_back({"recv_buf_bytes", "SO_RCVBUF of the request socket", static_cast<double>(recv_buf_bytes_.load())});
  for (const auto& [name, t] : batcher_.tenants())
    m.tenants.push_back({name, static_cast<double>(t.requests), static_cast<double>(t.rows),
                         static_cast<double>(t.rejected), static_cast<double>(t.expired),
                         static_cast<double>(t.in_flight)});
  m.latency = histogram_.Read();
  return m;
}

void RewardServer::PublishStatus(bool stopping) {
  try {
    const evblcm::server_status s = Status(stopping);
    if (status_channel_.Publish(s) != 0)
      LogError("publish", Count(&ServerCounters::publish_errors), "status on " + config_.status_channel);
  } catch (const std::exception& e) {
    LogError("internal", Count(&ServerCounters::internal_errors), std::string("status: ") + e.what());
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

void RewardServer::PublishReply(Reply& reply, int32_t reply_port, const std::string& reply_group) {
  reply.server_utime = NowMicros();
  bool fell_back = false;
  if (replies_.Publish(config_.reply_prefix + reply.client_id, reply, reply_port, reply_group, &fell_back) != 0)
    LogError("publish", Count(&ServerCounters::publish_errors),
             "reply to " + reply.client_id + " request " + std::to_string(reply.request_id));
  if (fell_back)
    LogError("publish", Count(&ServerCounters::publish_errors),
             "reply port " + std::to_string(reply_port) + (reply_group.empty() ? "" : " of group " + reply_group) +
                 " of " + reply.client_id +
                 " could not be opened: replied on the reply URL instead");
}

void RewardServer::RecordLatency(const Reply& reply, const Batcher::Item& item) {
  // a failure to record (a new client's window not allocated) must not keep the reply from going out
  try {
    const double us =
        std::chrono::duration<double, std::micro>(Batcher::Clock::now() - item.arrived()).count();
    histogram_.Record(us);
    if (reply.status == Reply::STATUS_OK) {
      latency_.Record(us);
      RecordTenantLatency(item.tenant, us);
    }
  } catch (const std::exception& e) {
    LogError("internal", Count(&ServerCounters::internal_errors),
             std::string("recording the latency of a reply: ") + e.what());
  }
}

void RewardServer::OnReply(Reply& reply, const Batcher::Item& item) {
  // runs on a batcher worker. The admission slot and the request id are released before the
  // reply goes out: a retry that arrives after the reply is scored again (the reply may be lost)
  {
    std::lock_guard<std::mutex> lock(ids_mutex_);
    in_flight_ids_.erase({item.request.client_id, item.request.request_id});
  }
  try {
    switch (reply.status) {
      case Reply::STATUS_OK:
        Count(&ServerCounters::replies_ok);
        std::atomic_ref<int64_t>(counts_.rows) += reply.rows;
        break;
      case Reply::STATUS_REJECTED_OVERLOADED:  // refused at admission, or preempted
        Count(&ServerCounters::rejected_overloaded);
        break;
      case Reply::STATUS_DEADLINE_EXCEEDED:
        Count(&ServerCounters::deadline_expired);
        break;
      default:
        LogError("internal", Count(&ServerCounters::internal_errors), reply.error);
    }
    // recorded before the reply goes out, so a client that has its reply and then asks for the
    // status finds it in the latency figures as well as in the counts
    RecordLatency(reply, item);
    PublishReply(reply, item.request.reply_port, item.request.reply_group);
  } catch (const std::exception& e) {
    LogError("internal", Count(&ServerCounters::internal_errors), e.what());
  }
}

void RewardServer::Admit(evblcm::reward_request request, std::shared_ptr<const RewardModel> model) {
  // a client's retry of a request still queued or scoring: it will be answered once
  {
    std::lock_guard<std::mutex> lock(ids_mutex_);
    if (!in_flight_ids_.insert({request.client_id, request.request_id}).second) {
      Count(&ServerCounters::duplicate_requests);
      return;
    }
  }
  // admission, fairness between clients, deadlines: the batcher's scheduler (server/scheduler.h);
  // whatever it decides, the request is answered exactly once through OnReply
  Batcher::Item item;
  item.received = Batcher::Clock::now();
  const int64_t now_ns = protocol::UnixNanosNow();     // one clock read for the socket wait and the deadline
  // known with the direct receiver (its arrival time is that of the request being delivered)
  item.socket_wait = SocketWait(receiver_ ? receiver_->arrival_unix_ns() : 0, now_ns);
  item.deadline = DeadlineOf(request, item.received, now_ns / 1000);
  item.tenant = request.group.empty() ? request.client_id : request.group;
  item.priority = static_cast<Priority>(request.priority);  // validated: 0-2
  item.request = std::move(request);
  item.model = std::move(model);
  // woken at the dispatch loop's Flush, once the socket is drained
  batcher_.Submit(std::move(item), Batcher::Wake::kAtFlush);
}

void RewardServer::OnRejected(const protocol::Rejection& r) {
  switch (r.kind) {
    case protocol::RejectKind::kAuth:
      LogError("auth", r.count,
               std::string("request refused: ") + protocol::AuthErrorName(r.auth) + " (" +
                   std::to_string(r.bytes) + " bytes); no reply" + protocol::AuthErrorHint(r.auth));
      return;
    case protocol::RejectKind::kDecode:
      LogError("decode", r.count, r.detail);  // no trustworthy client id: nothing to answer
      return;
    case protocol::RejectKind::kHandler:
      LogError("internal", Count(&ServerCounters::internal_errors), r.detail);
      return;
  }
}

void RewardServer::OnRequest(evblcm::reward_request&& request) {
  // on the dispatch thread, inside the channel's guard: what throws here is an internal error
  if (!protocol::ValidClientId(request.client_id)) {
    LogError("client_id", Count(&ServerCounters::client_id_errors),
             "request " + std::to_string(request.request_id) + " has an unusable client id");
    return;
  }
  Validation v = ValidateRequest(request, models_, config_.limits);
  if (v.status == Reply::STATUS_OK && request_port_ != 0 && request.reply_port == request_port_) {
    v.status = Reply::STATUS_BAD_REQUEST;
    v.error = "reply_port " + std::to_string(request.reply_port) +
              " is the server's request port: a client's replies need a port of its own";
  }
  if (v.status != Reply::STATUS_OK) {
    const char* kind = v.status == Reply::STATUS_UNKNOWN_MODEL ? "unknown_model"
                       : v.status == Reply::STATUS_TOO_LARGE   ? "too_large"
                                                               : "bad_request";
    const auto counter = v.status == Reply::STATUS_UNKNOWN_MODEL ? &ServerCounters::unknown_model
                         : v.status == Reply::STATUS_TOO_LARGE   ? &ServerCounters::too_large
                                                                 : &ServerCounters::bad_request;
    LogError(kind, Count(counter),
             request.client_id + " request " + std::to_string(request.request_id) + ": " + v.error);
    Reply reply = ErrorReply(request, v.status, v.error);
    // a port the request names is used unless it is what made the request bad
    const bool port_ok = request.reply_port >= 0 && request.reply_port <= 65535 &&
                         (request_port_ == 0 || request.reply_port != request_port_);
    const bool group_ok = port_ok && request.reply_port > 0 && protocol::MulticastGroupProblem(request.reply_group).empty();
    PublishReply(reply, port_ok ? request.reply_port : 0, group_ok ? request.reply_group : "");
    return;
  }
  Admit(std::move(request), std::move(v.model));
}

}  // namespace evb::server
