#include "server/reply_lanes.h"

#include <algorithm>
#include <utility>

#include "core/base/check.h"
#include "protocol/endpoints.h"
#include "protocol/publisher.h"
#include "protocol/udp_buffers.h"

namespace evb::server {

ReplyLanes::ReplyLanes(protocol::Publisher& shared, std::string reply_url, protocol::ChannelOptions options,
                       int max_lanes)
    : shared_(shared, "", options),
      reply_url_(std::move(reply_url)),
      udpm_port_(protocol::UdpmPort(reply_url_)),
      options_(std::move(options)),
      max_lanes_(max_lanes) {
  EVB_THROW_UNLESS(max_lanes_ >= 1 && max_lanes_ <= 65535,
                   "--max-reply-ports must be in [1, 65535], got " << max_lanes_);
}

std::shared_ptr<ReplyLanes::Lane> ReplyLanes::LaneFor(const Key& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = lanes_.find(key);
  if (it != lanes_.end()) {
    it->second->last_use = ++uses_;
    return it->second;
  }
  auto lane = std::make_shared<Lane>();
  try {
    // send only: the server's host does not join the worker host's group (protocol/publisher.h)
    lane->publisher = protocol::OpenPublisher(protocol::UdpmUrlWith(reply_url_, key.first, key.second));
  } catch (const std::exception&) {
    return nullptr;
  }
  lane->channel = std::make_unique<protocol::Channel<evblcm::reward_reply>>(*lane->publisher, "", options_);
  lane->last_use = ++uses_;
  if (static_cast<int>(lanes_.size()) >= max_lanes_) {
    // the least recently used lane goes (a publish still holding it finishes first)
    auto oldest = std::min_element(lanes_.begin(), lanes_.end(), [](const auto& a, const auto& b) {
      return a.second->last_use < b.second->last_use;
    });
    lanes_.erase(oldest);
  }
  lanes_.emplace(key, lane);
  return lane;
}

int ReplyLanes::Publish(const std::string& channel, const evblcm::reward_reply& reply, int32_t port,
                        const std::string& group, bool* fell_back) {
  if (fell_back != nullptr) *fell_back = false;
  if (port == 0 || !enabled()) return shared_.Publish(channel, reply);
  const std::shared_ptr<Lane> lane = LaneFor(Key{group, port});
  if (!lane) {
    if (fell_back != nullptr) *fell_back = true;
    return shared_.Publish(channel, reply);
  }
  return lane->channel->Publish(channel, reply);
}

int ReplyLanes::lanes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(lanes_.size());
}

}  // namespace evb::server
