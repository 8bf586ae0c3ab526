#include "tools/fault_relay.h"

#include <lcm/lcm-cpp.hpp>
#include <map>
#include <queue>
#include <thread>

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::tools {

void FaultSettings::Validate() const {
  EVB_THROW_UNLESS(drop >= 0 && drop < 1, "--drop must be in [0, 1), got " << drop);
  EVB_THROW_UNLESS(duplicate >= 0 && duplicate <= 1, "--duplicate must be in [0, 1], got " << duplicate);
  EVB_THROW_UNLESS(delay_min.count() >= 0 && delay_max >= delay_min,
                   "--delay-ms MIN:MAX needs 0 <= MIN <= MAX, got " << delay_min.count() / 1000.0 << ":"
                                                                    << delay_max.count() / 1000.0);
}

std::vector<std::chrono::microseconds> PlanDeliveries(const FaultSettings& s, Rng& rng) {
  const auto delay = [&] { return UniformInt(rng, s.delay_min.count(), s.delay_max.count()); };
  std::vector<std::chrono::microseconds> copies;
  if (Uniform01(rng) < s.drop) return copies;
  copies.emplace_back(delay());
  if (Uniform01(rng) < s.duplicate) copies.emplace_back(delay());
  return copies;
}

namespace {

using Clock = std::chrono::steady_clock;

struct Pending {
  Clock::time_point due;
  int64_t order;  // receive order of the message, for the reorder count
  int direction;  // 0 requests, 1 replies
  std::string channel;
  std::vector<uint8_t> bytes;
  bool operator>(const Pending& o) const { return due > o.due; }
};

}  // namespace

struct FaultRelay::Impl {
  FaultSettings settings;
  std::mt19937_64 rng;
  lcm::LCM request_in, request_out, reply_in, reply_out;
  std::priority_queue<Pending, std::vector<Pending>, std::greater<Pending>> queue;
  mutable std::mutex mutex;
  RelayCounters counters[2];
  int64_t received_order = 0;
  int64_t last_delivered_order[2] = {-1, -1};

  Impl(const std::string& client_url, const std::string& server_url, const FaultSettings& s)
      : settings(s),
        rng(s.seed),
        request_in(client_url),
        request_out(server_url),
        reply_in(protocol::ReplyUrlFor(server_url)),
        reply_out(protocol::ReplyUrlFor(client_url)) {
    EVB_THROW_UNLESS(request_in.good(), protocol::LcmOpenError(client_url) << " (client side)");
    EVB_THROW_UNLESS(request_out.good(), protocol::LcmOpenError(server_url) << " (server side)");
    EVB_THROW_UNLESS(reply_in.good(), protocol::LcmOpenError(protocol::ReplyUrlFor(server_url)));
    EVB_THROW_UNLESS(reply_out.good(), protocol::LcmOpenError(protocol::ReplyUrlFor(client_url)));
  }

  void Take(int direction, const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    std::lock_guard<std::mutex> lock(mutex);
    RelayCounters& c = counters[direction];
    ++c.received;
    const auto copies = PlanDeliveries(settings, rng);
    if (copies.empty()) ++c.dropped;
    if (copies.size() > 1) ++c.duplicated;
    const auto* data = static_cast<const uint8_t*>(rbuf->data);
    const int64_t order = received_order++;
    for (const auto& delay : copies)
      queue.push(Pending{Clock::now() + delay, order, direction, channel,
                         std::vector<uint8_t>(data, data + rbuf->data_size)});
  }
  void OnRequest(const lcm::ReceiveBuffer* rbuf, const std::string& channel) { Take(0, rbuf, channel); }
  void OnReply(const lcm::ReceiveBuffer* rbuf, const std::string& channel) { Take(1, rbuf, channel); }

  // publishes what is due; returns the time until the next delivery (capped)
  std::chrono::microseconds Deliver() {
    for (;;) {
      Pending p;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (queue.empty()) return std::chrono::microseconds(2000);
        const auto now = Clock::now();
        if (queue.top().due > now)
          return std::min<std::chrono::microseconds>(
              std::chrono::duration_cast<std::chrono::microseconds>(queue.top().due - now),
              std::chrono::microseconds(2000));
        p = queue.top();
        queue.pop();
        RelayCounters& c = counters[p.direction];
        ++c.forwarded;
        if (p.order < last_delivered_order[p.direction]) ++c.reordered;
        last_delivered_order[p.direction] = std::max(last_delivered_order[p.direction], p.order);
      }
      lcm::LCM& out = p.direction == 0 ? request_out : reply_out;
      out.publish(p.channel, p.bytes.data(), static_cast<unsigned int>(p.bytes.size()));
    }
  }
};

FaultRelay::FaultRelay(const std::string& client_url, const std::string& server_url,
                       const FaultSettings& settings) {
  settings.Validate();
  impl_ = std::make_unique<Impl>(client_url, server_url, settings);
  impl_->request_in.subscribe(".*", &Impl::OnRequest, impl_.get());
  impl_->reply_in.subscribe(".*", &Impl::OnReply, impl_.get());
}

FaultRelay::~FaultRelay() = default;

void FaultRelay::Run(const std::atomic<bool>* stop, std::chrono::milliseconds duration) {
  const auto until = duration.count() > 0 ? Clock::now() + duration : Clock::time_point::max();
  // the reply side pumps on its own thread; the scheduler runs between the request side's waits
  std::atomic<bool> done{false};
  std::thread replies([&] {
    while (!done.load()) impl_->reply_in.handleTimeout(20);
  });
  while (!(stop != nullptr && stop->load()) && Clock::now() < until) {
    const auto wait = impl_->Deliver();
    impl_->request_in.handleTimeout(static_cast<int>(std::max<int64_t>(1, wait.count() / 1000)));
  }
  done = true;
  replies.join();
}

RelayCounters FaultRelay::requests() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->counters[0];
}

RelayCounters FaultRelay::replies() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->counters[1];
}

}  // namespace evb::tools
