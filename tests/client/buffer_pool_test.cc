// VectorPool: what a request's memory is recycled through (client/buffer_pool.h): a vector given
// back is handed out again with its memory, the largest first, at most `keep` are kept, and a
// shared buffer returns to its pool when its last reference goes, or is simply freed when the
// pool is gone.
#include "client/buffer_pool.h"

#include <cstdint>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

namespace evb::client {
namespace {

TEST(VectorPoolTest, AGivenVectorIsTakenAgainWithItsMemoryEmptied) {
  VectorPool<double> pool(2);
  EXPECT_EQ(pool.Take().capacity(), 0u);  // nothing kept yet: a new vector
  std::vector<double> v(1000, 1.5);
  const double* memory = v.data();
  pool.Give(std::move(v));
  EXPECT_EQ(pool.kept(), 1u);
  std::vector<double> again = pool.Take();
  EXPECT_EQ(again.data(), memory);
  EXPECT_TRUE(again.empty());
  EXPECT_GE(again.capacity(), 1000u);
  EXPECT_EQ(pool.kept(), 0u);
  pool.Give(std::vector<double>{});  // no memory: not kept
  EXPECT_EQ(pool.kept(), 0u);
}

TEST(VectorPoolTest, KeepsTheLargestUpToItsBoundAndHandsOutTheLargestFirst) {
  VectorPool<uint8_t> pool(2);
  std::vector<uint8_t> small(10), large(1000), medium(100);
  const uint8_t* large_memory = large.data();
  const uint8_t* medium_memory = medium.data();
  pool.Give(std::move(small));
  pool.Give(std::move(large));
  pool.Give(std::move(medium));  // three given, two kept: the smallest goes
  EXPECT_EQ(pool.kept(), 2u);
  EXPECT_EQ(pool.Take().data(), large_memory);
  EXPECT_EQ(pool.Take().data(), medium_memory);
  EXPECT_EQ(pool.Take().capacity(), 0u);
}

TEST(VectorPoolTest, ASharedBufferGoesBackWhenItsLastReferenceGoes) {
  auto pool = std::make_shared<VectorPool<uint8_t>>(4);
  std::vector<uint8_t> bytes(5000, 7);
  const uint8_t* memory = bytes.data();
  std::shared_ptr<const std::vector<uint8_t>> shared = ShareFromPool(std::move(bytes), pool);
  ASSERT_EQ(shared->size(), 5000u);
  EXPECT_EQ((*shared)[4999], 7);
  auto second = shared;  // a resend's reference
  shared.reset();
  EXPECT_EQ(pool->kept(), 0u) << "given back while still referenced";
  second.reset();
  ASSERT_EQ(pool->kept(), 1u);
  EXPECT_EQ(pool->Take().data(), memory);
}

TEST(VectorPoolTest, ASharedBufferOutlivingItsPoolIsFreed) {
  auto pool = std::make_shared<VectorPool<uint8_t>>(4);
  std::shared_ptr<const std::vector<uint8_t>> shared = ShareFromPool(std::vector<uint8_t>(100, 1), pool);
  pool.reset();
  EXPECT_EQ(shared->size(), 100u);
  shared.reset();  // no pool to go back to (the sanitizers' builds check that nothing leaks or dangles)
}

}  // namespace
}  // namespace evb::client
