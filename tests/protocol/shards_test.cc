// Shard routing: the key hash is FNV-1a 64 (fixed values, so every host agrees), placed by jump
// consistent hashing: keys spread evenly, a new shard takes only its share and nothing moves between
// old shards, the moves between two layouts are listed; bad maps are refused.
#include "protocol/shards.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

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
  EXPECT_EQ(by_model.ShardFor("hopper-a", "c1"), JumpBucket(StableHash("hopper-a"), 3));
  EXPECT_EQ(by_model.ShardFor("hopper-a", "c1"), by_model.ShardFor("hopper-a", "c2"));
  EXPECT_EQ(by_client.ShardFor("m1", "client-7"), JumpBucket(StableHash("client-7"), 3));
  EXPECT_EQ(by_client.ShardFor("m1", "client-7"), by_client.ShardFor("m2", "client-7"));
  // 300 keys land on every shard, none with more than half
  int counts[3] = {0, 0, 0};
  for (int k = 0; k < 300; ++k) ++counts[by_model.ShardOf("model-" + std::to_string(k))];
  for (int c : counts) {
    EXPECT_GT(c, 60);
    EXPECT_LT(c, 150);
  }
}

TEST(ShardsTest, JumpBucketsAreEvenAndANewBucketTakesOnlyItsShare) {
  std::vector<uint64_t> keys;
  for (int k = 0; k < 20000; ++k) keys.push_back(StableHash("model-" + std::to_string(k)));
  for (uint64_t key : keys) EXPECT_EQ(JumpBucket(key, 1), 0u);
  for (size_t n = 1; n < 12; ++n) {
    std::vector<int> counts(n + 1, 0);
    int moved = 0;
    for (uint64_t key : keys) {
      const size_t before = JumpBucket(key, n), after = JumpBucket(key, n + 1);
      ASSERT_LT(after, n + 1);
      // a key stays or goes to the new bucket: never from one old bucket to another
      ASSERT_TRUE(after == before || after == n) << "key " << key << ": " << before << " -> " << after;
      moved += after != before;
      ++counts[after];
    }
    // the new bucket takes about 1 / (n + 1) of the keys (binomial: within 5 standard deviations)
    const double share = 1.0 / static_cast<double>(n + 1), sd = std::sqrt(keys.size() * share * (1 - share));
    EXPECT_NEAR(moved, keys.size() * share, 5 * sd) << n << " -> " << n + 1;
    for (int c : counts) EXPECT_NEAR(c, keys.size() * share, 5 * sd) << n + 1 << " buckets";
  }
}

TEST(ShardsTest, MovesBetweenLayoutsListTheKeysANewShardTakes) {
  std::vector<std::string> keys;
  for (int k = 0; k < 2000; ++k) keys.push_back("walker-" + std::to_string(k));
  const ShardMap three = ShardMap::Parse("u0,u1,u2", "model"), four = ShardMap::Parse("u0,u1,u2,u3", "model");
  const auto moves = MovesBetween(three, four, keys);
  // about a quarter move, every one to the new shard (a modulo would move about three quarters)
  EXPECT_GT(moves.size(), 400u);
  EXPECT_LT(moves.size(), 600u);
  for (const ShardMove& m : moves) {
    EXPECT_EQ(m.to, 3u) << m.key;
    EXPECT_EQ(m.from, three.ShardOf(m.key));
  }
  int by_modulo = 0;
  for (const auto& key : keys) by_modulo += StableHash(key) % 3 != StableHash(key) % 4;
  EXPECT_GT(by_modulo, 1300);
  EXPECT_TRUE(MovesBetween(four, four, keys).empty());
}

TEST(ShardsTest, BadMapsAreRefused) {
  EXPECT_THROW(ShardMap::Parse("u0,u0", "model"), InputError);
  EXPECT_THROW(ShardMap::Parse("u0,,u1", "model"), InputError);
  EXPECT_THROW(ShardMap::Parse("u0", "hash"), InputError);
  EXPECT_THROW(ShardMap({}, ShardBy::kModel), InputError);
  // reply URLs: one '|' at most, not empty after it, no two shards on one reply URL
  EXPECT_THROW(ShardMap::Parse("u0|r0|r1", "model"), InputError);
  EXPECT_THROW(ShardMap::Parse("u0|,u1", "model"), InputError);
  EXPECT_THROW(ShardMap::Parse("u0|r,u1|r", "model"), InputError);
  EXPECT_THROW(ShardMap({"u0", "u1"}, ShardBy::kModel, {"r0"}), InputError);
}

TEST(ShardsTest, AShardMayNameItsReplyUrlAndThePlacementIgnoresIt) {
  const ShardMap plain = ShardMap::Parse("udpm://239.255.77.1:7667?ttl=1,udpm://239.255.77.2:7667?ttl=1", "model");
  const ShardMap with_replies = ShardMap::Parse(
      "udpm://239.255.77.1:7667?ttl=1|udpm://239.255.78.1:7668?ttl=1,udpm://239.255.77.2:7667?ttl=1", "model");
  ASSERT_EQ(with_replies.size(), 2u);
  EXPECT_EQ(with_replies.urls()[0], "udpm://239.255.77.1:7667?ttl=1");
  EXPECT_EQ(with_replies.reply_url(0), "udpm://239.255.78.1:7668?ttl=1");
  EXPECT_EQ(with_replies.urls()[1], "udpm://239.255.77.2:7667?ttl=1");
  EXPECT_EQ(with_replies.reply_url(1), "");  // the request URL's port + 1
  EXPECT_EQ(plain.reply_url(0), "");
  // a reply URL changes where replies go, never which shard a key lands on
  for (int i = 0; i < 200; ++i) {
    const std::string key = "model-" + std::to_string(i);
    EXPECT_EQ(plain.ShardOf(key), with_replies.ShardOf(key)) << key;
  }
}

}  // namespace
}  // namespace evb::protocol
