#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace evb::protocol {

/// How requests are spread over several reward servers (deploy/README.md, "Sharding"): each
/// shard is a server on its own URL (its own port quartet). By model: shard k holds the models
/// whose name hashes to k, and a client sends each request to its model's shard. By client: every
/// shard holds every model, and a client sends everything to the shard its client id hashes to.
/// The placement is jump consistent hashing (Lamping and Veach 2014) of the key's FNV-1a 64 hash:
/// the same on every host, in every process and run, so servers and clients agree without
/// talking; and going from n to n + 1 shards moves only the keys the new shard takes (about
/// 1 / (n + 1) of them), where a modulo would move about n / (n + 1).
///
/// A shard is a request URL and, optionally, a reply URL: where that server publishes its status
/// and the replies to clients without a port of their own. Without one it is the request URL's
/// port + 1 on the same group, so a client that reads the shard's status joins the shard's request
/// group and its host receives every request sent to that shard; a reply URL on a group of its
/// own keeps a worker host's link to its own replies and the shards' status (docs/scaling.md).
enum class ShardBy : uint8_t { kModel = 0, kClient = 1 };

class ShardMap {
 public:
  /// Throws InputError when urls is empty or holds a URL twice. reply_urls is empty (every shard
  /// on its request URL's port + 1) or one per shard, "" for that default.
  ShardMap(std::vector<std::string> urls, ShardBy by, std::vector<std::string> reply_urls = {});
  /// Parses "SHARD1,SHARD2,..." where a shard is "REQUEST_URL" or "REQUEST_URL|REPLY_URL" (URLs
  /// hold no commas or bars) and "model" or "client".
  static ShardMap Parse(const std::string& shards, const std::string& by);

  size_t size() const { return urls_.size(); }
  ShardBy by() const { return by_; }
  /// The request URLs, one per shard.
  const std::vector<std::string>& urls() const { return urls_; }
  /// Shard k's reply URL as given, "" when it is the request URL's port + 1.
  const std::string& reply_url(size_t k) const { return reply_urls_.at(k); }
  /// The shard index of a key (a model name or a client id).
  size_t ShardOf(const std::string& key) const;
  /// The shard a request of this model from this client goes to.
  size_t ShardFor(const std::string& model, const std::string& client_id) const {
    return ShardOf(by_ == ShardBy::kModel ? model : client_id);
  }

 private:
  std::vector<std::string> urls_;
  ShardBy by_;
  std::vector<std::string> reply_urls_;  // one per shard, "" for the default
};

/// FNV-1a, 64 bits.
uint64_t StableHash(const std::string& key);

/// Jump consistent hash: the bucket in [0, buckets) of a 64-bit key. A key's bucket for n + 1
/// buckets is either its bucket for n or the new bucket n. Requires buckets >= 1.
size_t JumpBucket(uint64_t key, size_t buckets);

/// The keys whose shard differs between two layouts (a key's shard in each is ShardOf).
struct ShardMove {
  std::string key;
  size_t from = 0, to = 0;
};
std::vector<ShardMove> MovesBetween(const ShardMap& from, const ShardMap& to, const std::vector<std::string>& keys);

}  // namespace evb::protocol
