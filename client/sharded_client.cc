#include "client/sharded_client.h"

#include "core/base/check.h"

namespace evb::client {

ShardedRewardClient::ShardedRewardClient(protocol::ShardMap shards, ClientConfig config)
    : shards_(std::move(shards)) {
  EVB_THROW_UNLESS(config.reply_lcm_url.empty(),
                   "a sharded client takes each shard's reply URL from the shard map (REQUEST_URL|REPLY_URL), "
                   "not one reply URL for all; got reply URL "
                       << config.reply_lcm_url);
  if (config.client_id.empty()) config.client_id = protocol::MakeClientId("evb");
  client_id_ = config.client_id;
  EVB_THROW_UNLESS(config.reply_port <= 0 || config.reply_port + static_cast<int64_t>(shards_.size()) - 1 <= 65535,
                   "--reply-port " << config.reply_port << " leaves no port for shard " << shards_.size() - 1
                                   << " (shard k replies on the port + k)");
  for (size_t k = 0; k < shards_.size(); ++k) {
    ClientConfig c = config;
    c.lcm_url = shards_.urls()[k];
    c.reply_lcm_url = shards_.reply_url(k);  // "": the shard's request URL's port + 1
    // one port per shard: two clients of one id on one port would read each other's replies
    if (config.reply_port > 0) c.reply_port = config.reply_port + static_cast<int>(k);
    clients_.push_back(std::make_unique<RewardClient>(c));
  }
}

RewardClient& ShardedRewardClient::For(const std::string& model) const {
  return *clients_[shards_.ShardFor(model, client_id_)];
}

const std::string& ShardedRewardClient::UrlFor(const std::string& model) const {
  return shards_.urls()[shards_.ShardFor(model, client_id_)];
}

ModelClient::ModelClient(const std::string& model, const std::string& shards, const std::string& by,
                         ClientConfig config)
    : model_(model) {
  if (shards.empty()) {
    single_ = std::make_unique<RewardClient>(std::move(config));
  } else {
    sharded_ = std::make_unique<ShardedRewardClient>(protocol::ShardMap::Parse(shards, by), std::move(config));
  }
}

}  // namespace evb::client
