#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/base/check.h"
#include "core/base/serialize.h"
#include "learning/rl/gaussian_policy.h"
#include "tests/learning/rl/test_util.h"

namespace evb::rl::testing {
namespace {

// a small policy with a random log-std, so that no term of the formulas is trivially zero
GaussianPolicy SmallPolicy(uint64_t seed) {
  PolicyOptions o;
  o.hidden = {5, 4};
  o.output_scale = 1.0;
  GaussianPolicy p(3, 2, o, seed);
  Vector theta = p.params();
  theta.tail(2) = RandomVector(2, seed + 100, 0.3);
  p.SetParams(theta);
  return p;
}

GaussianPolicy WithParams(const GaussianPolicy& p, const Vector& theta) {
  GaussianPolicy q = p;
  q.SetParams(theta);
  return q;
}

TEST(GaussianPolicyTest, LogProbIsTheDiagonalGaussianDensity) {
  const GaussianPolicy dut = SmallPolicy(1);
  const RowMatrix z = RandomRows(4, 3, 2);
  const RowMatrix a = RandomRows(4, 2, 3);
  const RowMatrix mu = dut.Mean(z);
  const Vector logp = dut.LogProb(z, a);
  for (Eigen::Index i = 0; i < 4; ++i) {
    // product of two 1-D normal densities
    double density = 1.0;
    for (int j = 0; j < 2; ++j) {
      const double sigma = std::exp(dut.log_std()[j]);
      const double u = (a(i, j) - mu(i, j)) / sigma;
      density *= std::exp(-0.5 * u * u) / (sigma * std::sqrt(2 * std::numbers::pi));
    }
    EXPECT_NEAR(logp[i], std::log(density), 1e-12);
  }
}

TEST(GaussianPolicyTest, LogProbGradientMatchesCentralDifferences) {
  const GaussianPolicy dut = SmallPolicy(4);
  const RowMatrix z = RandomRows(6, 3, 5);
  const RowMatrix a = RandomRows(6, 2, 6);
  const Vector w = RandomVector(6, 7);
  // L(theta) = sum_i w_i log pi_theta(a_i | z_i)
  const auto loss = [&](const Vector& theta) { return WithParams(dut, theta).LogProb(z, a).dot(w); };
  nn::MlpWorkspace ws;
  dut.LogProb(z, a, ws);
  Vector grad(dut.num_params());
  dut.LogProbBackward(ws, a, w, grad);
  const Vector numeric = NumericGradient(loss, dut.params());
  const double tol = FdTolerance(std::abs(loss(dut.params())));
  for (Eigen::Index k = 0; k < grad.size(); ++k) EXPECT_NEAR(grad[k], numeric[k], tol) << "parameter " << k;
}

TEST(GaussianPolicyTest, EntropyAndKlHaveTheirClosedForms) {
  // entropy of N(mu, diag(sigma^2)): sum_j 0.5 log(2 pi e sigma_j^2)
  const GaussianPolicy dut = SmallPolicy(8);
  double entropy = 0.0;
  for (int j = 0; j < 2; ++j)
    entropy += 0.5 * std::log(2 * std::numbers::pi * std::numbers::e * std::exp(2 * dut.log_std()[j]));
  EXPECT_NEAR(dut.Entropy(), entropy, 1e-12);
  // KL(N(0, 1) || N(1, e)) = log(sqrt e) + (1 + 1) / (2 e) - 1/2 = 1 / e
  const RowMatrix mp = RowMatrix::Zero(1, 1), mq = RowMatrix::Ones(1, 1);
  const Vector sp = Vector::Zero(1), sq = Vector::Constant(1, 0.5);
  EXPECT_NEAR(GaussianPolicy::Kl(mp, sp, mq, sq)[0], 1.0 / std::numbers::e, 1e-15);
  // KL of a policy with itself is zero, and positive against a perturbed copy
  const RowMatrix z = RandomRows(5, 3, 9);
  EXPECT_EQ(dut.MeanKl(dut, z), 0.0);
  const GaussianPolicy other = WithParams(dut, dut.params() + 0.1 * RandomVector(dut.num_params(), 10));
  EXPECT_GT(dut.MeanKl(other, z), 0.0);
}

TEST(GaussianPolicyTest, FisherVectorProductIsTheHessianOfTheMeanKl) {
  const GaussianPolicy old = SmallPolicy(11);
  const RowMatrix z = RandomRows(7, 3, 12);
  const Vector theta0 = old.params();
  const Eigen::Index p = old.num_params();
  // f(theta) = mean_i KL(pi_old(.|z_i) || pi_theta(.|z_i)), its Hessian at theta_old by mixed differences
  const auto kl = [&](const Vector& theta) { return old.MeanKl(WithParams(old, theta), z); };
  const double h = 1e-4;
  Matrix hessian(p, p);
  for (Eigen::Index j = 0; j < p; ++j) {
    for (Eigen::Index k = 0; k <= j; ++k) {
      Vector pp = theta0, pm = theta0, mp = theta0, mm = theta0;
      pp[j] += h;
      pp[k] += h;
      pm[j] += h;
      pm[k] -= h;
      mp[j] -= h;
      mp[k] += h;
      mm[j] -= h;
      mm[k] -= h;
      hessian(j, k) = hessian(k, j) = (kl(pp) - kl(pm) - kl(mp) + kl(mm)) / (4 * h * h);
    }
  }
  // F e_k column by column
  nn::MlpWorkspace ws;
  old.Forward(z, ws);
  Matrix fisher(p, p);
  Vector column(p);
  for (Eigen::Index k = 0; k < p; ++k) {
    old.FisherVectorProduct(ws, Vector::Unit(p, k), column);
    fisher.col(k) = column;
  }
  // mixed differences: truncation ~ h^2 f'''', rounding ~ eps / h^2 on KL terms of order 1
  const double tol = 100 * (h * h + std::numeric_limits<double>::epsilon() / (h * h)) *
                     std::max(1.0, hessian.cwiseAbs().maxCoeff());
  for (Eigen::Index j = 0; j < p; ++j)
    for (Eigen::Index k = 0; k < p; ++k) EXPECT_NEAR(fisher(j, k), hessian(j, k), tol) << j << ", " << k;
  // the log-std block is 2 I
  EXPECT_DOUBLE_EQ(fisher(p - 1, p - 1), 2.0);
}

TEST(GaussianPolicyTest, SamplesHaveThePolicysMomentsAndRepeatWithTheSeed) {
  const GaussianPolicy dut = SmallPolicy(13);
  const int n = 20000;
  const RowMatrix z = RowMatrix::Constant(n, 3, 0.5);
  Rng rng(14);
  const RowMatrix a = dut.Sample(z, rng);
  const RowMatrix mu = dut.Mean(z.topRows(1));
  for (int j = 0; j < 2; ++j) {
    const double sigma = std::exp(dut.log_std()[j]);
    const double mean = a.col(j).mean();
    const double sd = std::sqrt((a.col(j).array() - mean).square().mean());
    // 5 standard errors: sigma / sqrt(n) for the mean, about sigma / sqrt(2 n) for the std
    EXPECT_NEAR(mean, mu(0, j), 5 * sigma / std::sqrt(n));
    EXPECT_NEAR(sd, sigma, 5 * sigma / std::sqrt(2.0 * n));
  }
  // the same generator state repeats the draws bit for bit
  Rng again(14);
  EXPECT_EQ(dut.Sample(z, again), a);
}

TEST(GaussianPolicyTest, SaveLoadRoundTripsAndRejectsCorruptRecords) {
  const GaussianPolicy dut = SmallPolicy(15);
  ByteWriter out;
  dut.Save(out);
  ByteReader in(out.bytes());
  const GaussianPolicy back = GaussianPolicy::Load(in);
  in.ExpectEnd();
  EXPECT_TRUE(back == dut);
  std::vector<uint8_t> bad = out.bytes();
  bad[0] ^= 1;
  ByteReader bad_in(bad);
  EXPECT_THROW(GaussianPolicy::Load(bad_in), FormatError);
}

TEST(GaussianPolicyTest, RejectsBadShapes) {
  EXPECT_THROW(GaussianPolicy(0, 1, PolicyOptions{}, 1), InputError);
  GaussianPolicy dut = SmallPolicy(16);
  EXPECT_THROW(dut.SetParams(Vector::Zero(3)), InputError);
  EXPECT_THROW(dut.LogProb(RandomRows(2, 3, 1), RandomRows(2, 3, 1)), InputError);
}

}  // namespace
}  // namespace evb::rl::testing
