#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include <lcm/lcm-cpp.hpp>

#include "evblcm/reward_reply.hpp"
#include "protocol/channel.h"

namespace evb::server {

/// Where replies go. A reward_request names a reply_port: 0 is the server's reply URL, shared
/// by every client on it; a port is that URL with this port instead, the client's own. LCM
/// delivers every datagram of a port to every socket bound to it, and each receiver reads the
/// channel name of each one, so on the shared URL every client's process receives (and drops)
/// every other client's replies; on its own port it receives only its own.
///
/// A request may also name a reply_group, the multicast group its host listens on (a group per
/// worker host: no other host receives its replies, docs/scaling.md); "" is the reply URL's.
///
/// A lane is a publisher (a send socket, protocol/publisher.h) on the reply URL with the client's group and
/// port, opened on first use and kept for the next replies; at most max_lanes are kept, the least recently
/// used closed first. Lanes exist only for a udpm reply URL; for another provider (memq, tests) every reply
/// goes on the shared instance. A lane that cannot be opened sends on the shared URL instead (the client
/// listens there too) and says so through Publish's fell_back.
///
/// Threading: Publish and lanes() from any thread (publishing is thread-safe; a lane closed
/// by eviction stays open until its last publish returns).
class ReplyLanes {
 public:
  /// shared must outlive this; reply_url is its URL (the lanes' template).
  ReplyLanes(protocol::Publisher& shared, std::string reply_url, protocol::ChannelOptions options,
             int max_lanes);

  /// Publishes reply on channel, through the lane of (group, port) (port 0: the shared instance;
  /// group "": the reply URL's); returns the publish result (0: sent). fell_back (may be null) is set
  /// when a lane could not be opened.
  int Publish(const std::string& channel, const evblcm::reward_reply& reply, int32_t port, const std::string& group,
              bool* fell_back);

  /// Lanes open now.
  int lanes() const;
  /// Whether replies can go to a client's port at all (a udpm reply URL).
  bool enabled() const { return udpm_port_ > 0; }

 private:
  struct Lane {
    std::shared_ptr<protocol::Publisher> publisher;  // no membership of the lane's group
    std::unique_ptr<protocol::Channel<evblcm::reward_reply>> channel;
    uint64_t last_use = 0;
  };
  using Key = std::pair<std::string, int32_t>;  // (group, port)
  std::shared_ptr<Lane> LaneFor(const Key& key);

  protocol::Channel<evblcm::reward_reply> shared_;
  const std::string reply_url_;
  const int udpm_port_;  // the reply URL's port, 0 when it is not udpm
  const protocol::ChannelOptions options_;
  const int max_lanes_;
  mutable std::mutex mutex_;
  std::map<Key, std::shared_ptr<Lane>> lanes_;
  uint64_t uses_ = 0;
};

}  // namespace evb::server
