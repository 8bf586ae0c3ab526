#include "core/estimators/red.h"

#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "core/base/check.h"
#include "core/metrics.h"
#include "core/registry.h"
#include "core/base/serialize.h"

namespace evb {
namespace {

// expert-like rows: a noisy 2-d linear manifold in R^6 (seeded)
RowMatrix ManifoldRows(Eigen::Index n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  RowMatrix a(2, 6);
  std::mt19937_64 fixed(7);  // the same manifold for every sample
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(fixed);
  RowMatrix z(n, 2), x(n, 6);
  for (Eigen::Index i = 0; i < z.size(); ++i) z.data()[i] = normal(rng);
  x = z * a;
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] += 0.1 * normal(rng);
  return x;
}

// small networks so that every test trains in well under a second
RedOptions SmallOptions(int epochs) {
  RedOptions o;
  o.hidden = 32;
  o.target_width = 32;
  o.target_layers = 2;
  o.outputs = 16;
  o.epochs = epochs;
  return o;
}

RedOptions TinyOptions() {
  RedOptions o;
  o.hidden = 4;
  o.target_width = 4;
  o.target_layers = 1;
  o.outputs = 2;
  o.ensemble = 2;
  o.epochs = 2;
  return o;
}

std::vector<uint8_t> SaveBytes(const Red& red) {
  ByteWriter out;
  red.Save(out);
  return out.bytes();
}

bool BitIdentical(const Vector& a, const Vector& b) {
  return a.size() == b.size() && (a.array() == b.array()).all();
}

const DescValue* Find(const Description& d, const std::string& key) {
  for (const auto& [k, v] : d)
    if (k == key) return &v;
  return nullptr;
}

TEST(RedTest, InSampleErrorFallsWithTraining) {
  const RowMatrix x = ManifoldRows(300, 1);
  Red few(SmallOptions(2)), many(SmallOptions(40));
  few.Fit(x, 5);
  many.Fit(x, 5);
  // same seed: same initial networks, so the same error before training
  EXPECT_EQ(few.initial_in_sample_omega(), many.initial_in_sample_omega());
  EXPECT_LT(few.final_in_sample_omega(), few.initial_in_sample_omega());
  EXPECT_LT(many.final_in_sample_omega(), 0.1 * few.final_in_sample_omega());
  EXPECT_NEAR(many.Score(x).mean(), many.final_in_sample_omega(), 1e-12);

  const Description d = many.Describe();
  for (const char* key : {"initial_in_sample_omega", "final_in_sample_omega", "final_epoch_loss",
                          "fit_seconds", "epochs", "hidden", "target_width", "outputs", "lr"})
    EXPECT_NE(Find(d, key), nullptr) << key;
  EXPECT_EQ(std::get<int64_t>(*Find(d, "epochs")), 40);
  EXPECT_EQ(std::get<double>(*Find(d, "final_in_sample_omega")), many.final_in_sample_omega());
}

TEST(RedTest, ErrorIsLargerOffSupport) {
  const RowMatrix x = ManifoldRows(400, 2);
  Red dut(SmallOptions(40));
  dut.Fit(x, 3);
  const RowMatrix held_out = ManifoldRows(400, 99);
  RowMatrix shifted = held_out.array() + 3.0;
  // the same rows with every column shuffled independently: the marginals stay, the manifold goes
  RowMatrix scrambled = held_out;
  std::mt19937_64 rng(4);
  for (Eigen::Index j = 0; j < scrambled.cols(); ++j)
    for (Eigen::Index i = scrambled.rows() - 1; i > 0; --i)
      std::swap(scrambled(i, j), scrambled(static_cast<Eigen::Index>(rng() % (i + 1)), j));

  const Vector on = dut.Score(x), near = dut.Score(held_out);
  const Vector far = dut.Score(shifted), off = dut.Score(scrambled);
  EXPECT_GT(far.mean(), 50.0 * on.mean());
  EXPECT_GT(off.mean(), 10.0 * near.mean());
  // reward = -Omega: expert rows should out-rank off-support rows
  EXPECT_GT(Auc(-near, -far), 0.99);
  EXPECT_GT(Auc(-near, -off), 0.95);
  EXPECT_TRUE((on.array() >= 0).all());
}

TEST(RedTest, SameSeedSameScoresOtherSeedOtherScores) {
  const RowMatrix x = ManifoldRows(200, 3);
  const RowMatrix probe = ManifoldRows(50, 4).array() + 1.0;
  Red a(SmallOptions(5)), b(SmallOptions(5)), c(SmallOptions(5));
  a.Fit(x, 17);
  b.Fit(x, 17);
  c.Fit(x, 18);
  EXPECT_TRUE(BitIdentical(a.Score(probe), b.Score(probe)));
  EXPECT_FALSE(BitIdentical(a.Score(probe), c.Score(probe)));
  EXPECT_TRUE(a.predictors()[0] == b.predictors()[0]);
}

// a two-member ensemble of the small networks, fitted on `rows` manifold rows with seed 4
Red FittedPair(Eigen::Index rows, uint64_t data_seed, int epochs) {
  RedOptions o = SmallOptions(epochs);
  o.ensemble = 2;
  Red red(o);
  red.Fit(ManifoldRows(rows, data_seed), 4);
  return red;
}

TEST(RedTest, SaveLoadIsBitIdentical) {
  const RowMatrix x = ManifoldRows(200, 5);
  RedOptions o = SmallOptions(3);
  o.ensemble = 2;
  o.raw = true;
  Red dut(o);
  dut.Fit(x, 8);
  const std::vector<uint8_t> bytes = SaveBytes(dut);

  // an empty estimator from the factory (default options) takes everything from the payload
  auto back = MakeRed(EstimatorOptions{});
  ByteReader in(bytes);
  back->Load(in);
  in.ExpectEnd();
  EXPECT_EQ(back->dim(), 6);
  EXPECT_FALSE(back->standardize_input());
  const RowMatrix probe = ManifoldRows(600, 6) * 1.5;
  EXPECT_TRUE(BitIdentical(dut.Score(probe), back->Score(probe)));
  EXPECT_EQ(SaveBytes(static_cast<const Red&>(*back)), bytes);
  EXPECT_EQ(back->Describe().size(), dut.Describe().size());
}

TEST(RedTest, Float32ScoresAreTheFloat64OnesWithinTheirRoundingAndSurviveALoad) {
  // the same fit scored in float64 and float32 (the networks' forward passes rounded to float32:
  // a relative error of Omega of order 1e-5 here, where the predictor is far from its target)
  Red dut = FittedPair(300, 11, 5);
  const RowMatrix probe = ManifoldRows(250, 12) * 1.5;
  const Vector omega64 = dut.Score(probe);
  dut.set_precision(Precision::kFloat32);
  EXPECT_EQ(dut.score_tile_rows(), 1);
  const Vector omega32 = dut.Score(probe);
  EXPECT_FALSE(BitIdentical(omega32, omega64)) << "float32 gave the float64 bits (not its kernels?)";
  for (Eigen::Index i = 0; i < probe.rows(); ++i) EXPECT_NEAR(omega32[i], omega64[i], 1e-4 * omega64[i]) << i;
  // a float32 estimator loads a payload and stays float32, with the same bits
  const std::vector<uint8_t> bytes = SaveBytes(dut);
  Red back;
  back.set_precision(Precision::kFloat32);
  ByteReader in(bytes);
  back.Load(in);
  EXPECT_EQ(back.precision(), Precision::kFloat32);
  EXPECT_TRUE(BitIdentical(back.Score(probe), omega32));
  // and back to float64: the float64 bits again
  dut.set_precision(Precision::kFloat64);
  EXPECT_TRUE(BitIdentical(dut.Score(probe), omega64));
}

TEST(RedTest, TruncatedOrCorruptedPayloadsThrowFormatError) {
  const RowMatrix x = ManifoldRows(50, 7);
  Red fitted(TinyOptions());
  fitted.Fit(x, 1);
  const std::vector<uint8_t> bytes = SaveBytes(fitted);

  Red dut(TinyOptions());
  dut.Fit(x, 2);
  const Vector before = dut.Score(x);
  for (size_t len = 0; len < bytes.size(); ++len) {
    ByteReader in(bytes.data(), len);
    EXPECT_THROW(dut.Load(in), FormatError) << "prefix " << len;
  }
  // header: tag(4) version(4) 8 x int32 options lr(8) raw(1) seed(8) dim(4) rows(8) 4 doubles
  const size_t kVersion = 4, kOptions = 8, kLr = 40, kRaw = 48, kDim = 57, kRows = 61, kDiag = 69,
               kNetworks = 101;
  std::vector<std::pair<size_t, std::vector<uint8_t>>> edits = {
      {0, {0x00}},                                      // tag
      {kVersion, {0x02}},                               // unknown version
      {kOptions + 0 * 4, {0x00}},                       // hidden 0
      {kOptions + 1 * 4 + 3, {0x80}},                   // predictor layers negative
      {kOptions + 2 * 4, {0x05}},                       // target width != stored networks
      {kOptions + 3 * 4, {0x11}},                       // target layers 17
      {kOptions + 5 * 4, {0x00}},                       // ensemble 0
      {kOptions + 5 * 4, {0x03}},                       // ensemble 3 > stored networks
      {kOptions + 6 * 4, {0x00}},                       // epochs 0
      {kOptions + 7 * 4 + 3, {0xff}},                   // batch negative
      {kLr + 6, {0xf8, 0x7f}},                          // lr NaN
      {kRaw, {0x02}},                                   // raw flag not 0/1
      {kDim, {0x00}},                                   // dim 0
      {kDim, {0x07}},                                   // dim != stored networks
      {kRows + 7, {0x80}},                              // negative row count
      {kDiag + 6, {0xf8, 0x7f}},                        // NaN diagnostic
      {kNetworks, {0x00}},                              // first network's tag
      {bytes.size() - 2, {0xf8, 0x7f}},                 // NaN last parameter
  };
  for (const auto& [at, patch] : edits) {
    std::vector<uint8_t> b = bytes;
    for (size_t i = 0; i < patch.size(); ++i) b[at + i] = patch[i];
    ByteReader in(b);
    EXPECT_THROW(dut.Load(in), FormatError) << "byte " << at;
  }
  // failed loads leave the estimator as it was
  EXPECT_TRUE(BitIdentical(dut.Score(x), before));
  ByteReader good(bytes);
  dut.Load(good);
  EXPECT_TRUE(BitIdentical(dut.Score(x), fitted.Score(x)));
}

TEST(RedTest, BadOptionsThrowInputErrorNamingTheOption) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"hidden", "0"},          {"hidden", "abc"},        {"hidden", "5000"},
      {"predictor-layers", "0"}, {"target-width", "0"},   {"target-layers", "0"},
      {"target-layers", "17"},  {"outputs", "0"},         {"ensemble", "0"},
      {"ensemble", "65"},       {"epochs", "0"},          {"epochs", "1.5"},
      {"batch", "0"},           {"lr", "0"},              {"lr", "-1e-3"},
      {"lr", "fast"},           {"lr", "2"},              {"raw", "maybe"},
  };
  for (const auto& [key, value] : bad) {
    EstimatorOptions o;
    o.Set(key, value);
    try {
      MakeRed(o);
      ADD_FAILURE() << "--" << key << " " << value << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--" + key), std::string::npos) << e.what();
    }
  }
  RedOptions o;
  o.outputs = 0;
  try {
    Red r(o);
    ADD_FAILURE() << "outputs 0 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--outputs"), std::string::npos) << e.what();
  }
  // valid values are consumed (so the registry's unknown-option check passes)
  EstimatorOptions good{{"hidden", "20"}, {"target-width", "20"}, {"epochs", "3"},
                        {"lr", "1e-4"},   {"ensemble", "2"},      {"raw", ""}};
  auto red = MakeRed(good);
  EXPECT_NO_THROW(good.RejectUnused("red"));
  const auto& ro = static_cast<const Red&>(*red).options();
  EXPECT_EQ(ro.hidden, 20);
  EXPECT_EQ(ro.ensemble, 2);
  EXPECT_DOUBLE_EQ(ro.lr, 1e-4);
  EXPECT_TRUE(ro.raw);
}

TEST(RedTest, ParallelScoreEqualsPerRowScoreBlock) {
  const Red dut = FittedPair(200, 9, 3);
  const RowMatrix probe = ManifoldRows(1000, 10) * 2.0;
  const Vector all = dut.Score(probe);  // > block_rows(): parallel blocks
  ASSERT_GT(probe.rows(), dut.block_rows());
  // block by block in order: the same GEMMs, so bit-identical
  for (Eigen::Index b = 0; b < probe.rows(); b += dut.block_rows()) {
    const Eigen::Index len = std::min(dut.block_rows(), probe.rows() - b);
    EXPECT_TRUE(BitIdentical(dut.Score(probe.middleRows(b, len)), all.segment(b, len)));
  }
  // one row at a time (a 1-row ScoreBlock is a GEMV): equal up to summation order
  for (Eigen::Index i = 0; i < probe.rows(); ++i) {
    const double one = dut.Score(probe.middleRows(i, 1))[0];
    EXPECT_NEAR(one, all[i], 1e-12 * (1.0 + all[i])) << "row " << i;
  }
}

TEST(RedTest, OmegaIsTheEnsembleMeanOfPerOutputSquaredErrors) {
  const RowMatrix x = ManifoldRows(100, 11);
  RedOptions o = SmallOptions(2);
  o.ensemble = 3;
  Red dut(o);
  dut.Fit(x, 6);
  const RowMatrix probe = ManifoldRows(20, 12);
  Vector expected = Vector::Zero(probe.rows());
  for (int k = 0; k < 3; ++k) {
    const RowMatrix diff = dut.predictors()[k].Forward(probe) - dut.targets()[k].Forward(probe);
    expected += diff.rowwise().squaredNorm() / static_cast<double>(o.outputs);
  }
  expected /= 3.0;
  EXPECT_LE((dut.Score(probe) - expected).cwiseAbs().maxCoeff(), 1e-14 * (1.0 + expected.maxCoeff()));
  // the members differ: independent seeds
  EXPECT_FALSE(dut.targets()[0] == dut.targets()[1]);
  EXPECT_FALSE(dut.predictors()[1] == dut.predictors()[2]);
}

TEST(RedTest, CloneUnfittedKeepsOptionsAndRefitsIdentically) {
  const RowMatrix x = ManifoldRows(100, 13);
  Red dut(SmallOptions(3));
  dut.Fit(x, 21);
  auto clone = dut.CloneUnfitted();
  EXPECT_EQ(clone->kind(), "red");
  EXPECT_EQ(clone->dim(), 0);
  EXPECT_THROW(clone->Score(x), InputError);
  clone->Fit(x, 21);
  EXPECT_TRUE(BitIdentical(clone->Score(x), dut.Score(x)));
  EXPECT_EQ(dut.default_tau(), 0.0);
  EXPECT_TRUE(dut.standardize_input());
}

TEST(RedTest, FitValidatesRowsAndHandlesLargeBatches) {
  Red dut(SmallOptions(2));
  EXPECT_THROW(dut.Fit(RowMatrix(0, 3), 1), InputError);
  RowMatrix bad = ManifoldRows(10, 14);
  bad(3, 2) = std::nan("");
  EXPECT_THROW(dut.Fit(bad, 1), InputError);
  // a batch larger than the data: one batch per epoch
  RedOptions o = SmallOptions(20);
  o.batch = 1000;
  Red big(o);
  const RowMatrix x = ManifoldRows(40, 15);
  big.Fit(x, 1);
  EXPECT_LT(big.final_in_sample_omega(), big.initial_in_sample_omega());
  EXPECT_THROW(big.Score(RowMatrix::Zero(2, 5)), InputError);
}

}  // namespace
}  // namespace evb
