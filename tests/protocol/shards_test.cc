// Shard routing: the hash is FNV-1a 64 (fixed values, so every host agrees), keys spread over
// the shards, bad maps are refused.
#include "protocol/shards.h"

#include <gtest/gtest.h>

#include "core/base/check.h"

namespace evb::protocol {
namespace {

TEST(ShardsTest, TheHashIsFnv1a64) {
  EXPECT_EQ(StableHash(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(StableHash("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(StableHash("foobar"), 0x85944171f73967e8ULL);
}

TEST(ShardsTest, RoutesByModelOrByClient) {
  const ShardMap by_model = ShardMap::Parse("u0,u1,u2", "model");
  const ShardMap by_client = ShardMap::Parse("u0,u1,u2", "client");
  EXPECT_EQ(by_model.size(), 3u);
  EXPECT_EQ(by_model.ShardFor("hopper-a", "c1"), StableHash("hopper-a") % 3);
  EXPECT_EQ(by_model.ShardFor("hopper-a", "c1"), by_model.ShardFor("hopper-a", "c2"));
  EXPECT_EQ(by_client.ShardFor("m1", "client-7"), StableHash("client-7") % 3);
  EXPECT_EQ(by_client.ShardFor("m1", "client-7"), by_client.ShardFor("m2", "client-7"));
  // 300 keys land on every shard, none with more than half
  int counts[3] = {0, 0, 0};
  for (int k = 0; k < 300; ++k) ++counts[by_model.ShardOf("model-" + std::to_string(k))];
  for (int c : counts) {
    EXPECT_GT(c, 60);
    EXPECT_LT(c, 150);
  }
}

TEST(ShardsTest, BadMapsAreRefused) {
  EXPECT_THROW(ShardMap::Parse("u0,u0", "model"), InputError);
  EXPECT_THROW(ShardMap::Parse("u0,,u1", "model"), InputError);
  EXPECT_THROW(ShardMap::Parse("u0", "hash"), InputError);
  EXPECT_THROW(ShardMap({}, ShardBy::kModel), InputError);
}

}  // namespace
}  // namespace evb::protocol
