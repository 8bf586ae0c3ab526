#pragma once

#include <memory>
#include <string>

#include "learning/rl/rollout.h"

namespace evb::workers {

/// A reward source that scores through a reward_server: each call is one RewardClient::Score of
/// its rows (the client splits a large call into pieces), the reward column of the reply. For
/// learners that step their environment themselves (`imitate --algo sac --sac-reward server`);
/// the rollout workers score through their own client.
///
/// url: the server's request URL; model: the name it serves; auth_key_file: "" or the server's
/// key (docs/security.md). Throws InputError when the client cannot be set up. Rewards throws
/// InputError naming the server's status and error when a call fails (after the client's retries,
/// within its deadline of 60 s).
std::unique_ptr<rl::RewardSource> OpenServerRewardSource(const std::string& url, const std::string& model,
                                                         const std::string& auth_key_file = "");

}  // namespace evb::workers
