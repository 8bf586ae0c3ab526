// ShardedRewardClient's construction rules: each shard's client listens on the shard's own reply
// URL (from the shard map, or the request URL's port + 1), a fixed reply port P becomes P + k for
// shard k (two clients of one id on one port would read each other's replies), and a reply URL
// for all shards is refused rather than silently ignored. Sockets on host-only udpm ports
// 43900-43915 (no server is needed: nothing is sent).

#include "client/sharded_client.h"

#include <gtest/gtest.h>

#include "core/base/check.h"

namespace evb::client {
namespace {

const std::string kShard0 = "udpm://239.255.76.67:43900?ttl=0";
const std::string kShard1 = "udpm://239.255.76.67:43904?ttl=0";
const std::string kReply1 = "udpm://239.255.76.68:43909?ttl=0";

TEST(ShardedRewardClientTest, EachShardHasItsOwnReplyUrlAndPort) {
  ClientConfig config;
  config.reply_port = 43912;
  const ShardedRewardClient sharded(protocol::ShardMap::Parse(kShard0 + "," + kShard1 + "|" + kReply1, "model"),
                                    config);
  ASSERT_EQ(sharded.shards().size(), 2u);
  EXPECT_EQ(sharded.shard(0).reply_port(), 43912);
  EXPECT_EQ(sharded.shard(1).reply_port(), 43913);
  EXPECT_EQ(sharded.shard(0).client_id(), sharded.shard(1).client_id());
  EXPECT_EQ(sharded.shard(0).client_id(), sharded.client_id());
  // requests go where the map says, whatever the reply URLs
  for (const std::string model : {"hopper", "walker", "cheetah", "ant"}) {
    const size_t k = sharded.shards().ShardOf(model);
    EXPECT_EQ(&sharded.For(model), &sharded.shard(k)) << model;
    EXPECT_EQ(sharded.UrlFor(model), k == 0 ? kShard0 : kShard1) << model;
  }
}

TEST(ShardedRewardClientTest, FreePortsDifferPerShard) {
  const ShardedRewardClient sharded(protocol::ShardMap::Parse(kShard0 + "," + kShard1, "client"), ClientConfig{});
  EXPECT_GT(sharded.shard(0).reply_port(), 0);
  EXPECT_GT(sharded.shard(1).reply_port(), 0);
  EXPECT_NE(sharded.shard(0).reply_port(), sharded.shard(1).reply_port());
}

TEST(ShardedRewardClientTest, OneReplyUrlForAllShardsOrNoPortLeftIsRefused) {
  const protocol::ShardMap map = protocol::ShardMap::Parse(kShard0 + "," + kShard1, "model");
  ClientConfig one_reply_url;
  one_reply_url.reply_lcm_url = kReply1;
  try {
    ShardedRewardClient(map, one_reply_url);
    FAIL() << "a reply URL for all shards was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("REQUEST_URL|REPLY_URL"), std::string::npos) << e.what();
  }
  ClientConfig last_port;
  last_port.reply_port = 65535;  // shard 1 would need 65536
  EXPECT_THROW(ShardedRewardClient(map, last_port), InputError);
}

}  // namespace
}  // namespace evb::client
