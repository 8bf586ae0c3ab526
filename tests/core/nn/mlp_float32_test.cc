// nn::MlpFloat32 against Mlp's float64 forward pass, and its row stability.
#include "core/nn/mlp_float32.h"

#include <gtest/gtest.h>

#include <random>

namespace evb::nn {
namespace {

RowMatrix RandomRows(Eigen::Index n, Eigen::Index d, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  RowMatrix x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  return x;
}

class MlpFloat32Test : public ::testing::TestWithParam<Activation> {};

TEST_P(MlpFloat32Test, MatchesTheFloat64ForwardPassAndIsRowStable) {
  // widths around the vector widths and RED's shapes: 14 inputs, hidden 37 and 128, 20 outputs
  Mlp net({14, 37, 128, 20}, {GetParam(), GetParam(), Activation::kLinear});
  net.InitializeGlorotUniform(3);
  Vector p = net.params();
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal(0.0, 0.1);
  for (Eigen::Index i = 0; i < p.size(); ++i) p[i] += normal(rng);  // non-zero biases too
  net.SetParams(p);
  const MlpFloat32 f32(net);
  ASSERT_EQ(f32.input_dim(), 14);
  ASSERT_EQ(f32.output_dim(), 20);
  const RowMatrix x = RandomRows(23, 14, 5);
  const RowMatrix want = net.Forward(x);
  const RowMatrixF xf = x.cast<float>();
  MlpFloat32::Workspace ws;
  const RowMatrixF all = f32.Forward(xf.data(), xf.rows(), xf.cols(), ws);
  ASSERT_EQ(all.rows(), 23);
  ASSERT_GE(all.cols(), 20);
  for (Eigen::Index r = 0; r < x.rows(); ++r)
    for (Eigen::Index j = 0; j < 20; ++j)
      EXPECT_NEAR(all(r, j), want(r, j), 2e-5 * (1.0 + std::abs(want(r, j)))) << "row " << r << " output " << j;
  // each row alone, and runs of 5 from every offset: the same bits
  for (Eigen::Index len : {Eigen::Index{1}, Eigen::Index{5}})
    for (Eigen::Index begin = 0; begin + len <= x.rows(); ++begin) {
      MlpFloat32::Workspace own;
      const RowMatrixF& part = f32.Forward(xf.row(begin).data(), len, xf.cols(), own);
      for (Eigen::Index i = 0; i < len; ++i)
        for (Eigen::Index j = 0; j < 20; ++j)
          ASSERT_EQ(part(i, j), all(begin + i, j)) << "rows from " << begin << " (" << len << "), output " << j;
    }
}

INSTANTIATE_TEST_SUITE_P(Activations, MlpFloat32Test,
                         ::testing::Values(Activation::kLinear, Activation::kRelu, Activation::kLeakyRelu,
                                           Activation::kTanh));

}  // namespace
}  // namespace evb::nn
