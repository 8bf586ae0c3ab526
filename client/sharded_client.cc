#include "client/sharded_client.h"

namespace evb::client {

ShardedRewardClient::ShardedRewardClient(protocol::ShardMap shards, ClientConfig config)
    : shards_(std::move(shards)) {
  if (config.client_id.empty()) config.client_id = protocol::MakeClientId("evb");
  client_id_ = config.client_id;
  for (const std::string& url : shards_.urls()) {
    ClientConfig c = config;
    c.lcm_url = url;
    c.reply_lcm_url = "";  // each shard's own reply port
    clients_.push_back(std::make_unique<RewardClient>(c));
  }
}

RewardClient& ShardedRewardClient::For(const std::string& model) const {
  return *clients_[shards_.ShardFor(model, client_id_)];
}

const std::string& ShardedRewardClient::UrlFor(const std::string& model) const {
  return shards_.urls()[shards_.ShardFor(model, client_id_)];
}

}  // namespace evb::client
