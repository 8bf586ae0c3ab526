#include "learning/learner/server_check.h"

#include <lcm/lcm-cpp.hpp>

#include <optional>

#include "core/base/check.h"
#include "protocol/channel.h"
#include "protocol/endpoints.h"

namespace evb::learner {

evblcm::server_status WaitForRewardServer(const std::string& reply_url, const std::string& status_channel,
                                          const std::string& model, int obs_dim, int act_dim,
                                          std::chrono::milliseconds timeout,
                                          std::shared_ptr<const protocol::AuthKey> key) {
  lcm::LCM lcm(reply_url);
  EVB_THROW_UNLESS(lcm.good(), protocol::LcmOpenError(reply_url));
  protocol::Channel<evblcm::server_status> channel(lcm, status_channel,
                                                   protocol::KeyedOptions(std::move(key), std::chrono::milliseconds(10000)));
  std::optional<evblcm::server_status> latest;
  std::string refused;
  channel.Subscribe([&](evblcm::server_status&& s) { latest = std::move(s); },
                    [&](const protocol::Rejection& r) { refused = r.detail; });
  const auto give_up = std::chrono::steady_clock::now() + timeout;
  while (!latest && std::chrono::steady_clock::now() < give_up) lcm.handleTimeout(50);
  EVB_THROW_UNLESS(latest || refused.empty(), "reward_server's status on " << status_channel << " at " << reply_url
                                                                          << " was refused: " << refused);
  EVB_THROW_UNLESS(latest, "no reward_server status on "
                               << status_channel << " at " << reply_url << " within " << timeout.count()
                               << " ms: start reward_server --model " << model << "=PATH with the same --lcm-url first");
  std::string held;
  for (const auto& m : latest->models) {
    if (m.name == model) {
      EVB_THROW_UNLESS(m.obs_dim == obs_dim && m.act_dim == act_dim,
                       "reward_server's model '" << model << "' takes obs_dim " << m.obs_dim << " and act_dim "
                                                 << m.act_dim << ", the environment has " << obs_dim << " and "
                                                 << act_dim);
      return *latest;
    }
    held += (held.empty() ? "" : ", ") + m.name;
  }
  EVB_THROW_UNLESS(false, "reward_server " << latest->server_id << " holds no model '" << model << "' (it holds: "
                                           << held << ")");
  return *latest;
}

}  // namespace evb::learner
