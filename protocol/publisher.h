#pragma once

#include <memory>
#include <string>

#include <lcm/lcm-cpp.hpp>

namespace evb::protocol {

/// An LCM instance that only publishes, without receiving its URL group's traffic.
///
/// LCM 1.3.1 joins a udpm URL's multicast group on the send socket of every instance
/// (lcm_udpm_create), not only when something subscribes. Multicast membership is per host and
/// group address, so a host whose process only sends on a group (a worker sending requests to a
/// shard's group, a server sending replies to a worker host's group) would take all of that
/// group's traffic at its NIC, which is what the per-host layout exists to avoid
/// (docs/scaling.md). This opens the instance and drops that membership again: on the process's
/// unbound UDP sockets (LCM's receive socket, made only on a subscription, is bound to the URL's
/// port first and keeps its membership), IP_DROP_MEMBERSHIP of the URL's group. Sending needs no membership, and
/// local delivery (IP_MULTICAST_LOOP) reaches every socket on the host that joined the group.
/// A later subscription on it still receives (LCM's receive socket joins the group itself) and
/// so brings the membership back. Any other provider (memq) is opened as is.
/// The result may be !good(): the caller checks, as for lcm::LCM.
std::shared_ptr<lcm::LCM> OpenPublisher(const std::string& url);

/// Whether this host (its network namespace) is a member of the IPv4 multicast group on any
/// interface, from /proc/net/igmp (false when that cannot be read).
bool HostJoinedGroup(const std::string& group);

}  // namespace evb::protocol
