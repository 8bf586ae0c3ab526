// The checked decoders of replies and status messages: what lcm-gen would decode is refused
// when a length field lies, bytes are missing or trailing, or the type is another.
#include "protocol/decoders.h"

#include <gtest/gtest.h>

namespace evb::protocol {
namespace {

template <typename M>
std::vector<uint8_t> Encode(const M& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

evblcm::reward_reply Reply() {
  evblcm::reward_reply r{};
  r.request_id = 9;
  r.client_id = "c1";
  r.request_send_utime = 123;
  r.error = "";
  r.rows = 3;
  r.omega = {1, 2, 3};
  r.reward = {0.5, 0.25, 0.125};
  return r;
}

TEST(WireDecodeTest, ValidRepliesAndStatusesRoundTrip) {
  std::string error;
  const auto bytes = Encode(Reply());
  const auto back = DecodeReply(bytes.data(), static_cast<int64_t>(bytes.size()), &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->reward, Reply().reward);
  EXPECT_EQ(back->request_send_utime, 123);
  evblcm::server_status s{};
  s.server_id = "h:1";
  s.num_models = 2;
  s.models.resize(2);
  s.models[1].name = "walker";
  s.requests = 77;
  s.mean_batch_rows = 12.5;
  const auto sb = Encode(s);
  const auto sback = DecodeStatus(sb.data(), static_cast<int64_t>(sb.size()), &error);
  ASSERT_TRUE(sback) << error;
  EXPECT_EQ(sback->models[1].name, "walker");
  EXPECT_EQ(sback->requests, 77);
  EXPECT_EQ(sback->mean_batch_rows, 12.5);
}

TEST(WireDecodeTest, LyingTruncatedTrailingAndForeignBytesAreRefused) {
  std::string error;
  auto bytes = Encode(Reply());
  // rows is the int32 right before the 6 doubles: claim 2^31 - 1 rows in a small message
  const size_t rows_at = bytes.size() - 6 * 8 - 4;
  ASSERT_EQ(bytes[rows_at + 3], 3);
  auto lying = bytes;
  lying[rows_at] = 0x7f;
  lying[rows_at + 1] = lying[rows_at + 2] = lying[rows_at + 3] = 0xff;
  EXPECT_FALSE(DecodeReply(lying.data(), static_cast<int64_t>(lying.size()), &error));
  EXPECT_NE(error.find("malformed reward_reply"), std::string::npos) << error;
  auto negative = bytes;
  negative[rows_at] = 0xff;
  EXPECT_FALSE(DecodeReply(negative.data(), static_cast<int64_t>(negative.size()), &error));
  EXPECT_FALSE(DecodeReply(bytes.data(), static_cast<int64_t>(bytes.size()) - 1, &error));
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_FALSE(DecodeReply(longer.data(), static_cast<int64_t>(longer.size()), &error));
  EXPECT_NE(error.find("trailing"), std::string::npos) << error;
  // a status is not a reply, and the other way round
  evblcm::server_status s{};
  const auto sb = Encode(s);
  EXPECT_FALSE(DecodeReply(sb.data(), static_cast<int64_t>(sb.size()), &error));
  EXPECT_NE(error.find("not a reward_reply"), std::string::npos) << error;
  EXPECT_FALSE(DecodeStatus(bytes.data(), static_cast<int64_t>(bytes.size()), &error));
  // a status claiming more models than it holds
  evblcm::server_status one{};
  one.num_models = 1;
  one.models.resize(1);
  auto ob = Encode(one);
  const size_t models_at = 8 + 8 + 4 + 1 + 8 + 1;  // hash, utime, "" (length 1 + NUL), start_utime, stopping
  ASSERT_EQ(ob[models_at + 3], 1);
  ob[models_at] = 0x10;
  EXPECT_FALSE(DecodeStatus(ob.data(), static_cast<int64_t>(ob.size()), &error));
}

}  // namespace
}  // namespace evb::protocol
