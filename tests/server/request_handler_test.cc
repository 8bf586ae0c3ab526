#include "server/request_handler.h"

#include <unistd.h>

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "core/fit.h"
#include "core/model_file.h"
#include "core/io/npy.h"
#include "protocol/decoders.h"
#include "tests/support/expert_data.h"
#include "tests/support/requests.h"
#include "tests/support/scratch_dir.h"

namespace evb::server {
namespace {

using Reply = evblcm::reward_reply;

class RequestHandlerTest : public ::testing::Test {
 protected:
  testing_support::ScratchDir scratch_{"request_handler_test_"};
  void SetUp() override {
    const testing_support::ExpertRows e = testing_support::LoadExpert("Hopper", 1000);
    obs_ = e.obs;
    act_ = e.act;
    path_ = scratch_.File("hopper.model");
    testing_support::SaveSmallEvbModel(e, path_);
    store_.Load("hopper", path_);
  }

  evblcm::reward_request Request(int first, int rows) const {
    evblcm::reward_request r = testing_support::MakeRequest(obs_, act_, 9, "w1", "hopper", first, rows);
    r.send_utime = 1;
    return r;
  }

  static std::vector<uint8_t> Encode(const evblcm::reward_request& r) {
    std::vector<uint8_t> buf(r.getEncodedSize());
    r.encode(buf.data(), 0, static_cast<int>(buf.size()));
    return buf;
  }

  Validation Check(const evblcm::reward_request& r) const { return ValidateRequest(r, store_, limits_); }

  RowMatrix obs_, act_;
  std::string path_;
  ModelStore store_;
  RequestLimits limits_;
};

TEST_F(RequestHandlerTest, ValidRequestScoresExactlyAsTheModel) {
  const evblcm::reward_request r = Request(100, 37);
  std::string error;
  const auto decoded = protocol::DecodeRequest(Encode(r).data(), r.getEncodedSize(), limits_.max_bytes, &error);
  ASSERT_TRUE(decoded.has_value()) << error;
  const Validation v = Check(*decoded);
  ASSERT_EQ(v.status, Reply::STATUS_OK) << v.error;
  const Reply reply = ScoreRequest(*decoded, *v.model);
  ASSERT_EQ(reply.status, Reply::STATUS_OK);
  EXPECT_EQ(reply.request_id, 9);
  EXPECT_EQ(reply.client_id, "w1");
  Vector omega, reward;
  LoadModel(path_).Score(ConcatRows(obs_.middleRows(100, 37), act_.middleRows(100, 37)), &omega, &reward);
  ASSERT_EQ(reply.rows, 37);
  for (int i = 0; i < 37; ++i) {
    EXPECT_EQ(reply.omega[i], omega[i]);
    EXPECT_EQ(reply.reward[i], reward[i]);
  }
  const Reply empty = ScoreRequest(Request(0, 0), *v.model);
  EXPECT_EQ(empty.status, Reply::STATUS_OK);
  EXPECT_EQ(empty.rows, 0);
}

TEST_F(RequestHandlerTest, MalformedBytesAreRefusedBeforeAllocation) {
  std::string error;
  std::vector<uint8_t> buf = Encode(Request(0, 4));
  // trailing and missing bytes
  std::vector<uint8_t> longer = buf;
  longer.push_back(0);
  EXPECT_FALSE(protocol::DecodeRequest(longer.data(), longer.size(), limits_.max_bytes, &error));
  EXPECT_FALSE(protocol::DecodeRequest(buf.data(), buf.size() - 3, limits_.max_bytes, &error));
  // garbage and the wrong message type
  std::vector<uint8_t> junk(200, 0xab);
  EXPECT_FALSE(protocol::DecodeRequest(junk.data(), junk.size(), limits_.max_bytes, &error));
  Reply reply = ErrorReply(Request(0, 1), Reply::STATUS_OK, "");
  std::vector<uint8_t> rbuf(reply.getEncodedSize());
  reply.encode(rbuf.data(), 0, static_cast<int>(rbuf.size()));
  EXPECT_FALSE(protocol::DecodeRequest(rbuf.data(), rbuf.size(), limits_.max_bytes, &error));
  EXPECT_NE(error.find("not a reward_request"), std::string::npos) << error;
  EXPECT_FALSE(protocol::DecodeRequest(junk.data(), 5, limits_.max_bytes, &error));
  EXPECT_NE(error.find("not a reward_request"), std::string::npos) << error;
  // a forged obs_len of 2^31 - 1 in a small message: refused, never resized
  evblcm::reward_request forged = Request(0, 1);
  std::vector<uint8_t> fbuf = Encode(forged);
  const size_t obs_len_at = 8 + 8 + 4 + 3 + 8 + 4 + 4 + 7 + 4 + 4 + 4;  // hash .. act_dim
  ASSERT_EQ(fbuf[obs_len_at + 3], 11);
  fbuf[obs_len_at] = 0x7f;
  fbuf[obs_len_at + 1] = fbuf[obs_len_at + 2] = fbuf[obs_len_at + 3] = 0xff;
  EXPECT_FALSE(protocol::DecodeRequest(fbuf.data(), fbuf.size(), limits_.max_bytes, &error));
  EXPECT_NE(error.find("malformed"), std::string::npos) << error;
  // a negative string length
  std::vector<uint8_t> neg = buf;
  neg[16] = 0xff;
  EXPECT_FALSE(protocol::DecodeRequest(neg.data(), neg.size(), limits_.max_bytes, &error));
  // over the size cap
  RequestLimits tiny;
  tiny.max_bytes = 100;
  EXPECT_FALSE(protocol::DecodeRequest(buf.data(), buf.size(), tiny.max_bytes, &error));
  EXPECT_NE(error.find("cap"), std::string::npos);
}

TEST_F(RequestHandlerTest, Float32RowsScoreAsTheModelScoresTheRowsRoundedToFloat32) {
  // version 5: the rows in float32; the reply is offline scoring of the same float32 values widened
  const evblcm::reward_request r = testing_support::WithFloat32Rows(Request(100, 37));
  ASSERT_TRUE(RowsInFloat32(r));
  std::string error;
  const auto decoded = protocol::DecodeRequest(Encode(r).data(), r.getEncodedSize(), limits_.max_bytes, &error);
  ASSERT_TRUE(decoded.has_value()) << error;
  EXPECT_EQ(decoded->obs_f32, r.obs_f32);
  EXPECT_LT(r.getEncodedSize(), Request(100, 37).getEncodedSize() * 0.55);  // about half the bytes
  const Validation v = Check(*decoded);
  ASSERT_EQ(v.status, Reply::STATUS_OK) << v.error;
  const Reply reply = ScoreRequest(*decoded, *v.model);
  ASSERT_EQ(reply.status, Reply::STATUS_OK);
  const RowMatrix rounded = ConcatRows(obs_.middleRows(100, 37), act_.middleRows(100, 37)).cast<float>().cast<double>();
  Vector omega, reward, omega64, reward64;
  const RewardModel model = LoadModel(path_);
  model.Score(rounded, &omega, &reward);
  model.Score(ConcatRows(obs_.middleRows(100, 37), act_.middleRows(100, 37)), &omega64, &reward64);
  ASSERT_EQ(reply.rows, 37);
  for (int i = 0; i < 37; ++i) {
    EXPECT_EQ(reply.omega[i], omega[i]);
    EXPECT_EQ(reply.reward[i], reward[i]);
    EXPECT_NEAR(reply.reward[i], reward64[i], 1e-4 * reward64[i]);  // and close to the float64 rows' reward
  }
  // a batch of a float32 and a float64 request: each as if alone
  const evblcm::reward_request r64 = Request(100, 37);
  const auto replies = ScoreBatch({&*decoded, &r64}, *v.model);
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[0].omega, reply.omega);
  EXPECT_EQ(replies[1].omega, std::vector<double>(omega64.data(), omega64.data() + 37));
}

TEST_F(RequestHandlerTest, EveryBadRequestGetsItsStatusAndReason) {
  const auto expect = [&](const evblcm::reward_request& r, int8_t status, const std::string& needle) {
    const Validation v = Check(r);
    EXPECT_EQ(v.status, status) << v.error;
    EXPECT_NE(v.error.find(needle), std::string::npos) << "expected '" << needle << "' in: " << v.error;
    EXPECT_EQ(v.model, nullptr);
  };
  evblcm::reward_request r = Request(0, 5);
  r.model = "walker";
  expect(r, Reply::STATUS_UNKNOWN_MODEL, "hopper");
  r = Request(0, 5);
  r.obs_len = 54;
  expect(r, Reply::STATUS_BAD_REQUEST, "obs_len");
  r = Request(0, 5);
  r.act_dim = 4;
  r.act.resize(20);
  r.act_len = 20;
  expect(r, Reply::STATUS_BAD_REQUEST, "act_dim 3");
  r = Request(0, 5);
  r.act[3 * 2 + 1] = NAN;
  expect(r, Reply::STATUS_BAD_REQUEST, "act has a non-finite value at row 2, column 1");
  r = Request(0, 5);
  r.obs[11 * 4 + 10] = INFINITY;
  expect(r, Reply::STATUS_BAD_REQUEST, "row 4, column 10");
  limits_.max_rows = 4;
  expect(Request(0, 5), Reply::STATUS_TOO_LARGE, "cap of 4");
  limits_.max_rows = 100;
  r = Request(0, 5);
  r.rows = -1;
  expect(r, Reply::STATUS_BAD_REQUEST, "rows -1");
  limits_.max_dim = 10;
  expect(Request(0, 5), Reply::STATUS_TOO_LARGE, "obs_dim + act_dim = 14");
  limits_ = RequestLimits{};
  // float32 rows: both formats at once, a size that is not rows * dim, a non-finite value
  r = testing_support::WithFloat32Rows(Request(0, 5));
  r.obs = std::vector<double>(55, 0.0);
  r.obs_len = 55;
  expect(r, Reply::STATUS_BAD_REQUEST, "a request carries one of them");
  r = testing_support::WithFloat32Rows(Request(0, 5));
  r.act_f32.pop_back();
  r.act_f32_len = 14;
  expect(r, Reply::STATUS_BAD_REQUEST, "act_f32_len 14 is not rows * act_dim = 15");
  r = testing_support::WithFloat32Rows(Request(0, 5));
  r.obs_f32[11 * 3 + 2] = NAN;
  expect(r, Reply::STATUS_BAD_REQUEST, "obs_f32 has a non-finite value at row 3, column 2");
}

TEST_F(RequestHandlerTest, ReloadKeepsTheOldModelOnABadFile) {
  const auto before = store_.Find("hopper");
  std::ofstream(path_, std::ios::binary | std::ios::trunc) << "garbage";
  const std::vector<std::string> failures = store_.ReloadAll();
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_NE(failures[0].find("kept its previous version"), std::string::npos) << failures[0];
  EXPECT_EQ(store_.Find("hopper"), before);
  EXPECT_THROW(store_.Load("other", path_), InputError);
  EXPECT_EQ(store_.Find("other"), nullptr);
}

}  // namespace
}  // namespace evb::server
