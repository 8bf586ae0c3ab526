#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "protocol/udpm_receiver.h"

namespace evb::client {

/// Opens the receiver of a reply port the client chose itself (ClientConfig::kAutoReplyPort).
/// A port the kernel reports free (protocol::FreeUdpPort) can be taken before the receiver binds
/// it, by a socket that does not share ports (SO_REUSEADDR unset: another process's ephemeral
/// send socket, as 32 client processes starting at once showed: "bind failed: Address already
/// in use"); then another port is picked, up to `attempts` in all. pick_port gives a candidate
/// (never `avoid`, the reply URL's own port, is used); url_of gives the URL to receive on for a
/// port. Returns the receiver, its port in *port; throws InputError naming the last URL and the
/// number of attempts when none could be bound. No port in `avoid` is used: the reply URL's own
/// (without a reply group) and the server's request port, which the server refuses as a reply
/// port (a worker host's kernel can offer it, the server's socket being on another host).
std::unique_ptr<protocol::UdpmReceiver> OpenReceiverOnFreePort(const std::function<int()>& pick_port,
                                                               const std::function<std::string(int)>& url_of,
                                                               const std::vector<int>& avoid,
                                                               size_t max_message_bytes, int* port,
                                                               int attempts = 8);

}  // namespace evb::client
