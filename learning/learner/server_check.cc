#include "learning/learner/server_check.h"

#include <lcm/lcm-cpp.hpp>

#include "core/base/check.h"
#include "protocol/endpoints.h"

namespace evb::learner {

namespace {
class StatusReceiver {
 public:
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const evblcm::server_status* msg) {
    latest = *msg;
    received = true;
  }
  evblcm::server_status latest;
  bool received = false;
};
}  // namespace

evblcm::server_status WaitForRewardServer(const std::string& reply_url, const std::string& status_channel,
                                          const std::string& model, int obs_dim, int act_dim,
                                          std::chrono::milliseconds timeout) {
  lcm::LCM lcm(reply_url);
  EVB_THROW_UNLESS(lcm.good(), protocol::LcmOpenError(reply_url));
  StatusReceiver receiver;
  lcm.subscribe(status_channel, &StatusReceiver::Handle, &receiver);
  const auto give_up = std::chrono::steady_clock::now() + timeout;
  while (!receiver.received && std::chrono::steady_clock::now() < give_up) lcm.handleTimeout(50);
  EVB_THROW_UNLESS(receiver.received, "no reward_server status on "
                                          << status_channel << " at " << reply_url << " within "
                                          << timeout.count() << " ms: start reward_server --model " << model
                                          << "=PATH with the same --lcm-url first");
  std::string held;
  for (const auto& m : receiver.latest.models) {
    if (m.name == model) {
      EVB_THROW_UNLESS(m.obs_dim == obs_dim && m.act_dim == act_dim,
                       "reward_server's model '" << model << "' takes obs_dim " << m.obs_dim
                                                 << " and act_dim " << m.act_dim << ", the environment has "
                                                 << obs_dim << " and " << act_dim);
      return receiver.latest;
    }
    held += (held.empty() ? "" : ", ") + m.name;
  }
  EVB_THROW_UNLESS(false, "reward_server " << receiver.latest.server_id << " holds no model '" << model
                                           << "' (it holds: " << held << ")");
  return receiver.latest;
}

}  // namespace evb::learner
