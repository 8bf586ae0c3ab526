#include "core/base/serialize.h"

#include <gtest/gtest.h>

namespace evb {
namespace {

TEST(SerializeTest, RoundTripsEveryKind) {
  ByteWriter out;
  Matrix m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  RowMatrix r = m;
  Vector v(2);
  v << -1.5, 1e300;
  out.Put<int32_t>(-7);
  out.Put<double>(0.25);
  out.PutString("hopper");
  out.PutVector(v);
  out.PutMatrix(m);
  out.PutRowMatrix(r);
  out.PutInts({1, -2, 3});
  ByteReader in(out.bytes());
  EXPECT_EQ(in.Get<int32_t>(), -7);
  EXPECT_EQ(in.Get<double>(), 0.25);
  EXPECT_EQ(in.GetString(), "hopper");
  EXPECT_EQ(in.GetVector(), v);
  EXPECT_EQ(in.GetMatrix(), m);
  EXPECT_EQ(in.GetRowMatrix(), r);
  EXPECT_EQ(in.GetInts(), (std::vector<int32_t>{1, -2, 3}));
  EXPECT_NO_THROW(in.ExpectEnd());
}

TEST(SerializeTest, TruncationAndImplausibleLengthsThrow) {
  ByteWriter out;
  out.PutString("abcdef");
  std::vector<uint8_t> cut(out.bytes().begin(), out.bytes().end() - 1);
  ByteReader in(cut);
  EXPECT_THROW(in.GetString(), FormatError);
  // a length field claiming more elements than bytes remain
  ByteWriter lie;
  lie.Put<uint64_t>(1ull << 60);
  ByteReader lie_in(lie.bytes());
  EXPECT_THROW(lie_in.GetVector(), FormatError);
  ByteWriter trailing;
  trailing.Put<int32_t>(1);
  ByteReader t(trailing.bytes());
  EXPECT_THROW(t.ExpectEnd(), FormatError);
}

TEST(SerializeTest, Fnv1aKnownValue) {
  // FNV-1a 64 of "a" is 0xaf63dc4c8601ec8c
  const uint8_t a = 'a';
  EXPECT_EQ(Fnv1a64(&a, 1), 0xaf63dc4c8601ec8cull);
}

}  // namespace
}  // namespace evb
