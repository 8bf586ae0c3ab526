#pragma once

#include <cstddef>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>

#include "protocol/udpm_sender.h"

namespace evb::protocol {

/// Where an endpoint that only publishes sends: on a udpm URL, a UdpmSender (LCM's datagrams
/// from a socket that never joins the URL's group, so the host does not receive the group's
/// traffic: a worker host sending requests to a shard's group, a server host sending replies to
/// a worker host's group; docs/scaling.md); on any other provider (memq, in tests and the
/// in-process bus), an lcm::LCM instance. A Publisher may also wrap an instance the caller has
/// (RewardClient and RewardServer given theirs).
///
/// Threading: Publish from any thread (both kinds are thread-safe).
class Publisher {
 public:
  /// Publishes through lcm (shared: it lives as long as any holder).
  explicit Publisher(std::shared_ptr<lcm::LCM> lcm);
  /// Publishes through sender.
  explicit Publisher(std::unique_ptr<UdpmSender> sender);

  /// Sends size bytes on channel; 0 when sent, as lcm::LCM::publish.
  int Publish(const std::string& channel, const void* data, size_t size);

  /// The LCM instance it publishes through (null for a udpm sender): for an in-process bus
  /// that also receives.
  const std::shared_ptr<lcm::LCM>& lcm() const { return lcm_; }

 private:
  std::shared_ptr<lcm::LCM> lcm_;
  std::unique_ptr<UdpmSender> sender_;
};

/// A publisher for url: a UdpmSender for udpm://, else a new lcm::LCM instance. Throws
/// InputError naming the URL (and the multicast-route fix, for LCM) when it cannot be opened.
std::shared_ptr<Publisher> OpenPublisher(const std::string& url);

/// Whether this host (its network namespace) is a member of the IPv4 multicast group on any
/// interface, from /proc/net/igmp (false when that cannot be read).
bool HostJoinedGroup(const std::string& group);

}  // namespace evb::protocol
