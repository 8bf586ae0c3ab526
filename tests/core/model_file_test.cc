#include "core/model_file.h"

#include <unistd.h>

#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "core/base/check.h"
#include "core/fit.h"
#include "core/registry.h"
#include "core/io/npy.h"
#include "tests/support/scratch_dir.h"

namespace evb {
namespace {

std::string TempPath(const std::string& name) {
  static const testing_support::ScratchDir dir("model_file_test_");  // removed at exit
  return dir.File(name);
}

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& b) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), b.size());
}

std::string LoadError(const std::string& path) {
  try {
    LoadModel(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// small, fast settings for every estimator
EstimatorOptions FastOptions(const std::string& kind) {
  if (kind == "evb") return {{"features", "64"}};
  if (kind == "ij") return {{"trees", "20"}};
  if (kind == "ntk") return {};
  if (kind == "kde") return {};
  if (kind == "red") return {{"epochs", "2"}};
  return {};
}

class ModelFileTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ModelFileTest, SaveLoadGivesBitIdenticalScores) {
  const std::string dir = EVB_DATA_DIR;
  RowMatrix obs = ReadNpy(dir + "/Walker2d-v2.observations.npy").topRows(1000);
  RowMatrix act = ReadNpy(dir + "/Walker2d-v2.actions.npy").topRows(1000);
  FitConfig config;
  config.estimator = GetParam();
  config.options = FastOptions(GetParam());
  config.traj_len = 500;
  config.tau_rule = TauRule::kFixed;
  config.tau = 0.7;
  config.seed = 5;
  const RewardModel model = FitRewardModel(obs, act, config);
  const std::string path = TempPath(GetParam() + ".model");
  SaveModel(path, model);
  const RewardModel loaded = LoadModel(path);
  const RowMatrix rows = ConcatRows(obs, act) * 1.1;
  Vector o1, r1, o2, r2;
  model.Score(rows, &o1, &r1);
  loaded.Score(rows, &o2, &r2);
  EXPECT_EQ(o1, o2);
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(loaded.info().seed, 5u);
  EXPECT_EQ(loaded.info().obs_dim, 17);
  EXPECT_EQ(loaded.transform().tau, 0.7);
  EXPECT_EQ(loaded.estimator().kind(), GetParam());
}

INSTANTIATE_TEST_SUITE_P(AllEstimators, ModelFileTest, ::testing::ValuesIn(EstimatorKinds()));

class ModelFileDamageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string dir = EVB_DATA_DIR;
    RowMatrix obs = ReadNpy(dir + "/Hopper-v2.observations.npy").topRows(1000);
    RowMatrix act = ReadNpy(dir + "/Hopper-v2.actions.npy").topRows(1000);
    FitConfig config;
    config.options.Set("basis", "linear");
    config.traj_len = 500;
    path_ = TempPath("good.model");
    SaveModel(path_, FitRewardModel(obs, act, config));
    bytes_ = ReadBytes(path_);
  }
  std::string path_;
  std::vector<uint8_t> bytes_;
};

TEST_F(ModelFileDamageTest, TruncatedFileIsRefusedNamingTheFile) {
  const std::string p = TempPath("truncated.model");
  WriteBytes(p, std::vector<uint8_t>(bytes_.begin(), bytes_.begin() + bytes_.size() / 2));
  const std::string e = LoadError(p);
  EXPECT_NE(e.find(p), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
}

TEST_F(ModelFileDamageTest, FlippedByteFailsTheChecksum) {
  std::vector<uint8_t> b = bytes_;
  b[b.size() / 2] ^= 0x40;
  const std::string p = TempPath("flipped.model");
  WriteBytes(p, b);
  EXPECT_NE(LoadError(p).find("checksum"), std::string::npos) << LoadError(p);
}

TEST_F(ModelFileDamageTest, WrongVersionAndWrongMagicAreNamed) {
  std::vector<uint8_t> b = bytes_;
  b[8] = 99;  // format version field
  const std::string p = TempPath("version.model");
  WriteBytes(p, b);
  EXPECT_NE(LoadError(p).find("version 99"), std::string::npos) << LoadError(p);
  b = bytes_;
  b[0] = 'X';
  WriteBytes(p, b);
  EXPECT_NE(LoadError(p).find("not an EVB model file"), std::string::npos);
  EXPECT_NE(LoadError(TempPath("absent.model")).find("cannot open"), std::string::npos);
}

TEST_F(ModelFileDamageTest, PrecisionIsStoredAndAVersion1FileIsFloat64) {
  // the fixture's evb model has the evb default, float32; a float64 fit of the same rows is kept as such
  const RewardModel model = LoadModel(path_);
  EXPECT_EQ(model.precision(), Precision::kFloat32);
  RewardModel f64 = RewardModel::Deserialize(model.Serialize());
  f64.set_precision(Precision::kFloat64);
  EXPECT_EQ(RewardModel::Deserialize(f64.Serialize()).precision(), Precision::kFloat64);

  // a version-1 file (no precision byte) is read as float64: rebuilt from this file's payload
  constexpr char kMagic[8] = {'E', 'V', 'B', 'M', 'O', 'D', 'E', 'L'};
  const FramePayload frame = ReadFrame(bytes_, kMagic, "model file", RewardModel::kFormatVersion);
  ASSERT_EQ(frame.version, 2u);
  ASSERT_EQ(frame.data[frame.size - 1], static_cast<uint8_t>(Precision::kFloat32));
  const std::vector<uint8_t> v1_payload(frame.data, frame.data + frame.size - 1);
  const RewardModel v1 = RewardModel::Deserialize(FrameWithChecksum(kMagic, 1, v1_payload));
  EXPECT_EQ(v1.precision(), Precision::kFloat64);
  const RowMatrix rows = RowMatrix::Constant(5, model.dim(), 0.3);
  Vector o1, r1, o2, r2;
  v1.Score(rows, &o1, &r1);
  f64.Score(rows, &o2, &r2);
  EXPECT_EQ(o1, o2);

  // an unknown precision code is named
  std::vector<uint8_t> bad_payload(frame.data, frame.data + frame.size);
  bad_payload.back() = 7;
  try {
    RewardModel::Deserialize(FrameWithChecksum(kMagic, 2, bad_payload));
    ADD_FAILURE() << "precision code 7 was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("precision code 7"), std::string::npos) << e.what();
  }
}

TEST(PrecisionTest, Float32IsRefusedWhereAnEstimatorHasNoFloat32Kernels) {
  try {
    MakeEstimator("ij", {{"precision", "float32"}});
    ADD_FAILURE() << "ij accepted --precision float32";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ij has no float32 scoring"), std::string::npos) << e.what();
  }
  try {  // kde's float32 kernel is its brute-force path's
    MakeEstimator("kde", {{"precision", "float32"}, {"kde-method", "kdtree"}});
    ADD_FAILURE() << "kde on the KD-tree path accepted --precision float32";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kde has no float32 scoring"), std::string::npos) << e.what();
  }
  EXPECT_EQ(MakeEstimator("kde", {{"precision", "float32"}})->precision(), Precision::kFloat32);
  try {
    MakeEstimator("evb", {{"precision", "half"}});
    ADD_FAILURE() << "--precision half was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--precision half is not one of"), std::string::npos) << e.what();
  }
  EXPECT_EQ(MakeEstimator("evb", {})->precision(), Precision::kFloat32);
  EXPECT_EQ(MakeEstimator("evb", {{"precision", "float64"}})->precision(), Precision::kFloat64);
  EXPECT_EQ(MakeEstimator("kde", {})->precision(), Precision::kFloat32);
  EXPECT_EQ(MakeEstimator("kde", {{"kde-method", "kdtree"}})->precision(), Precision::kFloat64);
}

TEST_F(ModelFileDamageTest, EveryTruncationIsRefusedNeverCrashes) {
  const std::string p = TempPath("cut.model");
  for (size_t len = 0; len < bytes_.size(); len += 7) {
    WriteBytes(p, std::vector<uint8_t>(bytes_.begin(), bytes_.begin() + len));
    EXPECT_FALSE(LoadError(p).empty()) << "a " << len << "-byte prefix was accepted";
  }
}

}  // namespace
}  // namespace evb
