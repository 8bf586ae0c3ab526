#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "evblcm/server_status.hpp"
#include "protocol/auth.h"

namespace evb::learner {

/// Waits up to timeout for a server_status on status_channel at reply_url and checks that the
/// server holds `model` with the given widths. A server with a key seals its status: `key` opens
/// it (null: none). Returns that status; throws InputError saying that reward_server must be
/// running first (no status in time), that its status is sealed and the key is missing or
/// another one, or which models it holds (model unknown or of other widths).
evblcm::server_status WaitForRewardServer(const std::string& reply_url, const std::string& status_channel,
                                          const std::string& model, int obs_dim, int act_dim,
                                          std::chrono::milliseconds timeout,
                                          std::shared_ptr<const protocol::AuthKey> key = nullptr);

}  // namespace evb::learner
