#include "core/nn/mlp.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/base/check.h"
#include "core/base/serialize.h"
#include "core/nn/adam.h"

namespace evb::nn {
namespace {

using Acts = std::vector<Activation>;

// central differences: truncation error ~ h^2 f''' / 6, rounding ~ eps |L| / h; h = 1e-5 balances
// them near 1e-10 per unit scale, and the check allows a factor of 1000 over that for f''' and
// for the accumulated rounding of the network's sums
constexpr double kStep = 1e-5;
double FiniteDifferenceTolerance(double scale) {
  const double eps = std::numeric_limits<double>::epsilon();
  return 1000.0 * (kStep * kStep + eps / kStep) * std::max(1.0, scale);
}

RowMatrix RandomRows(Eigen::Index n, Eigen::Index d, uint64_t seed, double sd = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sd);
  RowMatrix x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  return x;
}

Vector RandomVector(Eigen::Index n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Vector v(n);
  for (Eigen::Index i = 0; i < n; ++i) v[i] = normal(rng);
  return v;
}

// a scalar test loss L = sum(R .* y(x)): dL/dy = R, so Backward(R) must give dL/dtheta, dL/dx
double Loss(const Mlp& net, const RowMatrix& x, const RowMatrix& r) {
  return (net.Forward(x).array() * r.array()).sum();
}

struct Case {
  std::string name;
  std::vector<int> sizes;
  Acts acts;
};

std::vector<Case> GradientCases() {
  std::vector<Case> cases;
  const std::pair<const char*, Activation> kinds[] = {{"linear", Activation::kLinear},
                                                      {"relu", Activation::kRelu},
                                                      {"leaky", Activation::kLeakyRelu},
                                                      {"tanh", Activation::kTanh}};
  for (const auto& [name, a] : kinds) {
    // one hidden layer, linear head (the usual shape)
    cases.push_back({std::string(name) + "_3_5_2", {3, 5, 2}, {a, Activation::kLinear}});
    // deeper, the activation on every layer including the output
    cases.push_back({std::string(name) + "_4_7_6_3_all", {4, 7, 6, 3}, {a, a, a}});
  }
  // a mixed stack like TRPO's tanh policy feeding a leaky head
  cases.push_back({"mixed_5_8_8_1",
                   {5, 8, 8, 1},
                   {Activation::kTanh, Activation::kRelu, Activation::kLeakyRelu}});
  return cases;
}

class MlpGradientTest : public ::testing::TestWithParam<Case> {};

TEST_P(MlpGradientTest, ParameterGradientMatchesCentralDifferences) {
  const Case& c = GetParam();
  Mlp dut(c.sizes, c.acts, 0.2);
  dut.InitializeGlorotUniform(11);
  // nonzero biases so every term of the gradient is exercised
  Vector p = dut.params() + 0.1 * RandomVector(dut.num_params(), 12);
  dut.SetParams(p);
  const RowMatrix x = RandomRows(6, c.sizes.front(), 13);
  const RowMatrix r = RandomRows(6, c.sizes.back(), 14);

  MlpWorkspace ws;
  dut.Forward(x, ws);
  Vector grad(dut.num_params());
  dut.Backward(ws, r, grad);

  const double tol = FiniteDifferenceTolerance(std::abs(Loss(dut, x, r)));
  for (Eigen::Index i = 0; i < dut.num_params(); ++i) {
    Mlp plus = dut, minus = dut;
    plus.mutable_params()[i] += kStep;
    minus.mutable_params()[i] -= kStep;
    const double fd = (Loss(plus, x, r) - Loss(minus, x, r)) / (2 * kStep);
    EXPECT_NEAR(grad[i], fd, tol) << c.name << " parameter " << i;
  }
}

TEST_P(MlpGradientTest, InputGradientMatchesCentralDifferences) {
  const Case& c = GetParam();
  Mlp dut(c.sizes, c.acts, 0.2);
  dut.InitializeGlorotUniform(21);
  const RowMatrix x = RandomRows(5, c.sizes.front(), 22);
  const RowMatrix r = RandomRows(5, c.sizes.back(), 23);

  MlpWorkspace ws;
  dut.Forward(x, ws);
  Vector grad(dut.num_params());
  RowMatrix dx;
  dut.Backward(ws, r, grad, &dx);
  ASSERT_EQ(dx.rows(), x.rows());
  ASSERT_EQ(dx.cols(), x.cols());

  const double tol = FiniteDifferenceTolerance(std::abs(Loss(dut, x, r)));
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    for (Eigen::Index j = 0; j < x.cols(); ++j) {
      RowMatrix xp = x, xm = x;
      xp(i, j) += kStep;
      xm(i, j) -= kStep;
      const double fd = (Loss(dut, xp, r) - Loss(dut, xm, r)) / (2 * kStep);
      EXPECT_NEAR(dx(i, j), fd, tol) << c.name << " input " << i << "," << j;
    }
  }
}

TEST_P(MlpGradientTest, TangentMatchesDifferencesAndIsAdjointToBackward) {
  const Case& c = GetParam();
  Mlp dut(c.sizes, c.acts, 0.2);
  dut.InitializeGlorotUniform(31);
  const RowMatrix x = RandomRows(4, c.sizes.front(), 32);
  const Vector v = RandomVector(dut.num_params(), 33);

  MlpWorkspace ws;
  dut.Forward(x, ws);
  RowMatrix jv;
  dut.Tangent(ws, v, jv);

  // forward mode against central differences along v
  Mlp plus = dut, minus = dut;
  plus.SetParams(dut.params() + kStep * v);
  minus.SetParams(dut.params() - kStep * v);
  const RowMatrix fd = (plus.Forward(x) - minus.Forward(x)) / (2 * kStep);
  const double scale = v.norm() * std::max(1.0, dut.Forward(x).cwiseAbs().maxCoeff());
  EXPECT_LE((jv - fd).cwiseAbs().maxCoeff(), FiniteDifferenceTolerance(scale)) << c.name;

  // <R, J v> = <J^T R, v> up to rounding
  const RowMatrix r = RandomRows(4, c.sizes.back(), 34);
  Vector jt_r(dut.num_params());
  dut.Backward(ws, r, jt_r);
  const double lhs = (r.array() * jv.array()).sum(), rhs = jt_r.dot(v);
  EXPECT_NEAR(lhs, rhs, 1e-12 * (1.0 + std::abs(lhs))) << c.name;
}

std::string CaseName(const ::testing::TestParamInfo<Case>& p) { return p.param.name; }

INSTANTIATE_TEST_SUITE_P(Shapes, MlpGradientTest, ::testing::ValuesIn(GradientCases()), CaseName);

TEST(MlpTest, ForwardMatchesHandComputation) {
  Mlp dut({2, 2, 1}, {Activation::kLeakyRelu, Activation::kLinear}, 0.2);
  Vector p(dut.num_params());
  // W1 = [[1, -1], [2, 0.5]] column-major, b1 = [0, -1], W2 = [1; 3], b2 = [0.5]
  p << 1, 2, -1, 0.5, 0, -1, 1, 3, 0.5;
  dut.SetParams(p);
  RowMatrix x(1, 2);
  x << 1, -1;
  // z1 = [1 - 2, -1 - 0.5 - 1] = [-1, -2.5] -> leaky 0.2 -> [-0.2, -0.5]; y = -0.2 - 1.5 + 0.5
  EXPECT_DOUBLE_EQ(dut.Forward(x)(0, 0), -1.2);
  EXPECT_EQ(dut.weight(0)(1, 0), 2);
  EXPECT_EQ(dut.bias(0)(1), -1);
  EXPECT_EQ(dut.param_offset(1), 6);
}

TEST(MlpTest, BatchedForwardMatchesRowByRow) {
  Mlp dut({6, 32, 32, 4}, {Activation::kTanh, Activation::kRelu, Activation::kLinear});
  dut.InitializeGlorotUniform(5);
  const RowMatrix x = RandomRows(300, 6, 6);
  const RowMatrix y = dut.Forward(x);
  for (Eigen::Index i = 0; i < x.rows(); i += 37) {
    const RowMatrix yi = dut.Forward(x.row(i));
    EXPECT_LE((yi.row(0) - y.row(i)).cwiseAbs().maxCoeff(), 1e-13);
  }
}

TEST(MlpTest, FlatParametersRoundTripInLayerOrder) {
  Mlp dut({3, 4, 2}, {Activation::kRelu, Activation::kLinear});
  EXPECT_EQ(dut.num_params(), 3 * 4 + 4 + 4 * 2 + 2);
  const Vector p = RandomVector(dut.num_params(), 7);
  dut.SetParams(p);
  EXPECT_TRUE((dut.params().array() == p.array()).all());
  // layout: W_l column-major then b_l, layer after layer
  for (int l = 0; l < dut.num_layers(); ++l) {
    const Eigen::Index off = dut.param_offset(l);
    const auto w = dut.weight(l);
    for (Eigen::Index j = 0; j < w.cols(); ++j)
      for (Eigen::Index i = 0; i < w.rows(); ++i) EXPECT_EQ(w(i, j), p[off + i + j * w.rows()]);
    for (Eigen::Index j = 0; j < w.cols(); ++j)
      EXPECT_EQ(dut.bias(l)(j), p[off + w.size() + j]);
  }
  Mlp other({3, 4, 2}, {Activation::kRelu, Activation::kLinear});
  other.SetParams(dut.params());
  EXPECT_TRUE(other == dut);
  EXPECT_THROW(dut.SetParams(Vector::Zero(3)), InputError);
  Vector bad = p;
  bad[2] = std::nan("");
  EXPECT_THROW(dut.SetParams(bad), InputError);
}

TEST(MlpTest, InitialisationIsDeterministicBySeed) {
  Mlp a({10, 200, 50}, {Activation::kLeakyRelu, Activation::kLinear});
  Mlp b = a, c = a;
  a.InitializeGlorotUniform(42);
  b.InitializeGlorotUniform(42);
  c.InitializeGlorotUniform(43);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
  // glorot-uniform: |w| <= sqrt(6 / (fan_in + fan_out)), variance a^2 / 3, biases zero
  const double bound = std::sqrt(6.0 / 250.0);
  const auto w = a.weight(1);
  EXPECT_LE(w.cwiseAbs().maxCoeff(), bound);
  const double var = w.array().square().mean();
  EXPECT_NEAR(var, bound * bound / 3.0, 0.1 * bound * bound / 3.0);
  EXPECT_TRUE(a.bias(0).isZero(0.0));
  EXPECT_TRUE(a.bias(1).isZero(0.0));

  // normc: each unit's fan-in vector has the requested norm, the last layer its own scale
  Mlp n({10, 100, 100, 3}, {Activation::kTanh, Activation::kTanh, Activation::kLinear});
  Mlp n2 = n;
  n.InitializeNormc(3, 1.0, 0.01);
  n2.InitializeNormc(3, 1.0, 0.01);
  EXPECT_TRUE(n == n2);
  for (Eigen::Index j = 0; j < 100; ++j) EXPECT_NEAR(n.weight(0).col(j).norm(), 1.0, 1e-12);
  for (Eigen::Index j = 0; j < 3; ++j) EXPECT_NEAR(n.weight(2).col(j).norm(), 0.01, 1e-14);
}

TEST(MlpTest, SaveLoadRoundTripIsBitIdentical) {
  Mlp dut({5, 16, 16, 3}, {Activation::kTanh, Activation::kLeakyRelu, Activation::kLinear}, 0.1);
  dut.InitializeGlorotUniform(9);
  ByteWriter out;
  dut.Save(out);
  out.Put<uint32_t>(77);  // a trailing field must stay unread
  ByteReader in(out.bytes());
  const Mlp back = Mlp::Load(in);
  EXPECT_EQ(in.Get<uint32_t>(), 77u);
  EXPECT_TRUE(back == dut);
  EXPECT_EQ(back.leaky_slope(), 0.1);
  const RowMatrix x = RandomRows(20, 5, 10);
  EXPECT_TRUE((back.Forward(x).array() == dut.Forward(x).array()).all());
}

TEST(MlpTest, LoadRejectsTruncatedAndCorruptedBytes) {
  Mlp dut({3, 4, 2}, {Activation::kRelu, Activation::kLinear});
  dut.InitializeGlorotUniform(1);
  ByteWriter out;
  dut.Save(out);
  const std::vector<uint8_t> bytes = out.bytes();
  for (size_t len = 0; len < bytes.size(); ++len) {
    ByteReader in(bytes.data(), len);
    EXPECT_THROW(Mlp::Load(in), FormatError) << "prefix " << len;
  }
  // layout: tag(4) layers(4) sizes(3 x 4) activations(2) slope(8) count(8) params
  auto corrupt = [&](size_t at, uint8_t value) {
    std::vector<uint8_t> b = bytes;
    b[at] = value;
    return b;
  };
  const size_t kLayers = 4, kWidth0 = 8, kAct0 = 20, kSlope = 22, kCount = 30, kParam0 = 38;
  for (const auto& [at, value] :
       std::vector<std::pair<size_t, uint8_t>>{{0, 0x00},          // tag
                                               {kLayers, 0x00},    // zero layers
                                               {kLayers, 0x41},    // 65 layers
                                               {kWidth0, 0x00},    // zero width
                                               {kWidth0 + 3, 0x7f},  // huge width
                                               {kAct0, 0x09},      // unknown activation
                                               {kSlope + 7, 0x7f},  // slope NaN / huge
                                               {kCount, 0x05},     // parameter count mismatch
                                               {kParam0 + 7, 0x7f}}) {  // a NaN parameter
    std::vector<uint8_t> b = corrupt(at, value);
    if (at == kParam0 + 7) b[kParam0 + 6] = 0xf8;
    if (at == kSlope + 7) b[kSlope + 6] = 0xf8;
    ByteReader in(b);
    EXPECT_THROW(Mlp::Load(in), FormatError) << "byte " << at;
  }
}

TEST(MlpTest, ConstructorRejectsBadArchitectures) {
  EXPECT_THROW(Mlp({3}, {}), InputError);
  EXPECT_THROW(Mlp({3, 2}, {}), InputError);
  EXPECT_THROW(Mlp({3, 0, 2}, {Activation::kRelu, Activation::kLinear}), InputError);
  EXPECT_THROW(Mlp({3, 2}, {Activation::kLeakyRelu}, 1.5), InputError);
  EXPECT_THROW(Mlp({3, 2}, {Activation::kLeakyRelu}, -0.1), InputError);
  Mlp ok({3, 2}, {Activation::kLinear});
  EXPECT_THROW(ok.Forward(RowMatrix::Zero(2, 4)), InputError);
  MlpWorkspace ws;
  Vector grad(ok.num_params());
  EXPECT_THROW(ok.Backward(ws, RowMatrix::Zero(2, 2), grad), InputError);
}

TEST(AdamTest, MinimisesAnIllConditionedQuadratic) {
  // f(x) = 0.5 sum_i a_i (x_i - c_i)^2 with a spread over four decades
  const int n = 8;
  Vector a(n), c(n);
  for (int i = 0; i < n; ++i) {
    a[i] = std::pow(10.0, -2.0 + 4.0 * i / (n - 1));
    c[i] = 0.5 * i - 1.7;
  }
  AdamOptions o;
  o.learning_rate = 0.05;
  Adam dut(n, o);
  Vector x = Vector::Zero(n);
  // the first step moves every coordinate by about the learning rate (m / sqrt(v) = sign g)
  Vector g = (a.array() * (x - c).array()).matrix();
  dut.Step(x, g);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(std::abs(x[i]), o.learning_rate, 1e-5);
  for (int t = 0; t < 5000; ++t) {
    g = (a.array() * (x - c).array()).matrix();
    dut.Step(x, g);
  }
  EXPECT_EQ(dut.steps(), 5001);
  EXPECT_LE((x - c).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(AdamTest, SaveLoadContinuesIdentically) {
  const int n = 5;
  Adam a(n);
  Vector x = RandomVector(n, 3), g = RandomVector(n, 4);
  for (int t = 0; t < 10; ++t) a.Step(x, g * (t + 1));
  ByteWriter out;
  a.Save(out);
  ByteReader in(out.bytes());
  Adam b = Adam::Load(in);
  in.ExpectEnd();
  Vector xa = x, xb = x;
  a.Step(xa, g);
  b.Step(xb, g);
  EXPECT_TRUE((xa.array() == xb.array()).all());
  for (size_t len = 0; len < out.bytes().size(); ++len) {
    ByteReader cut(out.bytes().data(), len);
    EXPECT_THROW(Adam::Load(cut), FormatError);
  }
}

TEST(AdamTest, RejectsBadOptionsAndSizes) {
  AdamOptions o;
  o.learning_rate = 0;
  EXPECT_THROW(Adam(3, o), InputError);
  o = {};
  o.beta2 = 1.0;
  EXPECT_THROW(Adam(3, o), InputError);
  Adam ok(3);
  Vector x(2), g(2);
  EXPECT_THROW(ok.Step(x, g), InputError);
  EXPECT_THROW(ok.set_learning_rate(-1), InputError);
}

}  // namespace
}  // namespace evb::nn
