#pragma once

#include <chrono>
#include <string>

#include "evblcm/server_status.hpp"

namespace evb::learner {

/// Waits up to timeout for a server_status on status_channel at reply_url and checks that the
/// server holds `model` with the given widths. Returns that status; throws InputError saying that
/// reward_server must be running first (no status in time), or which models it holds (model
/// unknown or of other widths).
evblcm::server_status WaitForRewardServer(const std::string& reply_url, const std::string& status_channel,
                                          const std::string& model, int obs_dim, int act_dim,
                                          std::chrono::milliseconds timeout);

}  // namespace evb::learner
