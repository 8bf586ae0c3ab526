#include "learning/workers/server_reward_source.h"

#include <chrono>
#include <utility>

#include "client/reward_client.h"
#include "core/base/check.h"
#include "protocol/auth.h"

namespace evb::workers {

namespace {

class ServerRewardSource : public rl::RewardSource {
 public:
  ServerRewardSource(client::ClientConfig config, std::string model)
      : model_(std::move(model)), client_(std::move(config)) {}
  std::string name() const override { return "reward_server " + model_; }
  void Rewards(RowsRef obs, RowsRef act, Vector* rewards) override {
    const client::ScoreResult r = client_.Score(model_, obs, act);
    EVB_THROW_UNLESS(r.ok(), "reward_server: scoring " << obs.rows() << " rows with '" << model_
                                                       << "' failed (" << client::ScoreStatusName(r.status)
                                                       << "): " << r.error);
    EVB_THROW_UNLESS(r.reward.size() == obs.rows(),
                     "reward_server: " << r.reward.size() << " rewards for " << obs.rows() << " rows");
    *rewards = r.reward;
  }

 private:
  std::string model_;
  client::RewardClient client_;
};

}  // namespace

std::unique_ptr<rl::RewardSource> OpenServerRewardSource(const std::string& url, const std::string& model,
                                                         const std::string& auth_key_file) {
  client::ClientConfig config;
  config.lcm_url = url;
  config.deadline = std::chrono::milliseconds(60000);
  if (!auth_key_file.empty())
    config.auth_key = std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(auth_key_file));
  return std::make_unique<ServerRewardSource>(std::move(config), model);
}

}  // namespace evb::workers
