#pragma once

#include <memory>
#include <string>
#include <vector>

#include "client/reward_client.h"
#include "protocol/shards.h"

namespace evb::client {

/// Clients of several reward servers, one RewardClient per shard (on the shard's reply URL, by
/// default its request URL's port + 1), with requests routed by protocol::ShardMap: by model
/// name, or by this client's id. All shard clients share one client id (config.client_id,
/// generated when empty), so routing by client is stable for the process's life. A fixed reply
/// port P (config.reply_port > 0) gives shard k's client the port P + k: two clients of one id
/// must not share a port, they would read each other's replies. A reply group applies to every
/// shard.
///
/// Threading: as RewardClient; For() is const and safe from any thread.
class ShardedRewardClient {
 public:
  ShardedRewardClient(protocol::ShardMap shards, ClientConfig config);
  /// The client of the shard that serves `model` for this client.
  RewardClient& For(const std::string& model) const;
  /// The URL that serves `model` for this client.
  const std::string& UrlFor(const std::string& model) const;
  const protocol::ShardMap& shards() const { return shards_; }
  const std::string& client_id() const { return client_id_; }
  /// Shard k's client.
  RewardClient& shard(size_t k) const { return *clients_.at(k); }

 private:
  protocol::ShardMap shards_;
  std::string client_id_;
  std::vector<std::unique_ptr<RewardClient>> clients_;
};

/// The client of one model's requests, as the tools take it: a RewardClient on config's URL when
/// `shards` is empty, else the client of the shard (ShardMap::Parse(shards, by)) that serves
/// `model`. Owns what it made.
class ModelClient {
 public:
  ModelClient(const std::string& model, const std::string& shards, const std::string& by, ClientConfig config);
  RewardClient& get() const { return single_ ? *single_ : sharded_->For(model_); }
  /// The request URL of the server that answers.
  const std::string& url() const { return single_ ? single_->config().lcm_url : sharded_->UrlFor(model_); }
  /// How many shards (0: one server, no shard map).
  size_t shards() const { return sharded_ ? sharded_->shards().size() : 0; }

 private:
  std::string model_;
  std::unique_ptr<RewardClient> single_;
  std::unique_ptr<ShardedRewardClient> sharded_;
};

}  // namespace evb::client
