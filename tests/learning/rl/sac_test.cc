#include "learning/rl/sac.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/base/check.h"
#include "learning/rl/float_adam.h"
#include "learning/rl/float_mlp.h"
#include "learning/rl/replay_buffer.h"
#include "learning/rl/squashed_gaussian_policy.h"

namespace evb::rl {
namespace {

// an independent double-precision forward pass of a FloatMlp's parameters (ReLU hidden, linear
// output, layout W_l column-major then b_l): the reference the float code is checked against
Eigen::MatrixXd ReferenceForward(const std::vector<int>& sizes, const Eigen::VectorXd& p,
                                 const Eigen::MatrixXd& x) {
  Eigen::MatrixXd h = x;
  Eigen::Index at = 0;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    const Eigen::Map<const Eigen::MatrixXd> w(p.data() + at, sizes[l], sizes[l + 1]);
    at += static_cast<Eigen::Index>(sizes[l]) * sizes[l + 1];
    const Eigen::Map<const Eigen::VectorXd> b(p.data() + at, sizes[l + 1]);
    at += sizes[l + 1];
    Eigen::MatrixXd z = h * w;
    z.rowwise() += b.transpose();
    h = l + 2 < sizes.size() ? Eigen::MatrixXd(z.cwiseMax(0.0)) : z;
  }
  return h;
}

FloatRows RandomFloatRows(Eigen::Index n, Eigen::Index d, uint64_t seed, double sd = 1.0) {
  Rng rng(seed);
  FloatRows x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(sd * StandardNormal(rng));
  return x;
}

// central difference in double of f at p, step h (kinks of ReLU are h/|z| away: negligible at 1e-6)
Eigen::VectorXd NumericGradient(const std::function<double(const Eigen::VectorXd&)>& f, Eigen::VectorXd p,
                                double h = 1e-6) {
  Eigen::VectorXd g(p.size());
  for (Eigen::Index k = 0; k < p.size(); ++k) {
    const double keep = p[k];
    p[k] = keep + h;
    const double up = f(p);
    p[k] = keep - h;
    const double down = f(p);
    p[k] = keep;
    g[k] = (up - down) / (2 * h);
  }
  return g;
}

// float32 gradients carry ~1e-7 relative rounding per operation: a few 1e-5 at these sizes
void ExpectClose(const Eigen::VectorXd& numeric, const FloatVector& analytic, double tol) {
  ASSERT_EQ(numeric.size(), analytic.size());
  const double scale = std::max(1.0, numeric.cwiseAbs().maxCoeff());
  for (Eigen::Index k = 0; k < numeric.size(); ++k)
    EXPECT_NEAR(numeric[k], analytic[k], tol * scale) << "entry " << k;
}

TEST(FloatMlpTest, ForwardMatchesADoubleReference) {
  FloatMlp net({3, 8, 8, 2});
  net.Initialize(5);
  const FloatRows x = RandomFloatRows(6, 3, 11);
  FloatMlpWorkspace ws;
  const FloatRows y = net.Forward(x, ws);
  const Eigen::MatrixXd ref = ReferenceForward(net.sizes(), net.params().cast<double>(), x.cast<double>());
  EXPECT_LT((y.cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(FloatMlpTest, BackwardMatchesFiniteDifferencesForParametersAndInputs) {
  FloatMlp net({4, 16, 16, 3});
  net.Initialize(7);
  const FloatRows x = RandomFloatRows(8, 4, 13);
  const FloatRows w = RandomFloatRows(8, 3, 17);  // L = sum w .* y
  FloatMlpWorkspace ws;
  net.Forward(x, ws);
  FloatVector grad;
  FloatRows dx;
  net.Backward(ws, w, &grad, &dx);
  const Eigen::MatrixXd xd = x.cast<double>(), wd = w.cast<double>();
  const auto by_params = [&](const Eigen::VectorXd& p) {
    return (ReferenceForward(net.sizes(), p, xd).array() * wd.array()).sum();
  };
  ExpectClose(NumericGradient(by_params, net.params().cast<double>()), grad, 2e-5);
  const Eigen::VectorXd pd = net.params().cast<double>();
  const auto by_input = [&](const Eigen::VectorXd& flat) {
    const Eigen::MatrixXd xi = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(flat.data(), 8, 4);
    return (ReferenceForward(net.sizes(), pd, xi).array() * wd.array()).sum();
  };
  const Eigen::Matrix<double, -1, -1, Eigen::RowMajor> xr = xd;
  const FloatRows dxr = dx;
  ExpectClose(NumericGradient(by_input, Eigen::Map<const Eigen::VectorXd>(xr.data(), 32)),
              Eigen::Map<const FloatVector>(dxr.data(), 32), 2e-5);
}

TEST(FloatMlpTest, SaveLoadRoundTripsAndRejectsCorruption) {
  FloatMlp net({2, 5, 1});
  net.Initialize(3);
  ByteWriter w;
  net.Save(w);
  ByteReader r(w.bytes());
  const FloatMlp back = FloatMlp::Load(r);
  EXPECT_EQ(back.sizes(), net.sizes());
  EXPECT_EQ(back.params(), net.params());
  std::vector<uint8_t> cut(w.bytes().begin(), w.bytes().end() - 3);
  ByteReader rc(cut);
  EXPECT_THROW(FloatMlp::Load(rc), FormatError);
}

TEST(PolyakTest, AveragesTowardsTheSource) {
  FloatVector target(3), source(3);
  target << 1, 2, 3;
  source << 11, 12, 13;
  PolyakAverage(source, 0.1f, target);
  EXPECT_FLOAT_EQ(target[0], 2.0f);
  EXPECT_FLOAT_EQ(target[1], 3.0f);
  EXPECT_FLOAT_EQ(target[2], 4.0f);
  PolyakAverage(source, 1.0f, target);
  EXPECT_EQ(target, source);
  EXPECT_THROW(PolyakAverage(source, 1.5f, target), InputError);
}

TEST(FloatAdamTest, FirstStepMovesEachParameterByTheLearningRate) {
  // bias correction makes step 1 exactly lr * g / (|g| + eps) = lr sign(g)
  FloatAdam adam(3, 0.01f);
  FloatVector p = FloatVector::Zero(3), g(3);
  g << 2, -0.5, 1e-3;
  adam.Step(p, g);
  EXPECT_NEAR(p[0], -0.01f, 1e-6);
  EXPECT_NEAR(p[1], 0.01f, 1e-6);
  EXPECT_NEAR(p[2], -0.01f, 1e-4);
}

// the squashed Gaussian in double from the network's raw output, the naive formula
struct ReferenceSample {
  Eigen::MatrixXd action;
  Eigen::VectorXd log_prob;
};
ReferenceSample ReferenceSquashed(const SquashedGaussianPolicy& pi, const Eigen::VectorXd& p,
                                  const Eigen::MatrixXd& obs, const Eigen::MatrixXd& eps) {
  const int d = pi.act_dim();
  const Eigen::MatrixXd raw = ReferenceForward(pi.net().sizes(), p, obs);
  const double lo = SquashedGaussianPolicy::kLogStdMin, hi = SquashedGaussianPolicy::kLogStdMax;
  ReferenceSample s;
  s.action.resize(obs.rows(), d);
  s.log_prob = Eigen::VectorXd::Zero(obs.rows());
  for (Eigen::Index i = 0; i < obs.rows(); ++i)
    for (int j = 0; j < d; ++j) {
      const double mu = raw(i, j);
      const double log_std = lo + 0.5 * (hi - lo) * (std::tanh(raw(i, d + j)) + 1.0);
      const double sigma = std::exp(log_std);
      const double u = mu + sigma * eps(i, j);
      const double a = std::tanh(u);
      s.action(i, j) = a;
      // log N(u; mu, sigma) - log(1 - tanh(u)^2)
      s.log_prob[i] += -0.5 * std::pow((u - mu) / sigma, 2) - std::log(sigma) -
                       0.5 * std::log(2 * std::numbers::pi) - std::log(1.0 - a * a);
    }
  return s;
}

TEST(SquashedGaussianPolicyTest, LogProbMatchesTheDirectFormula) {
  SquashedGaussianPolicy pi(3, 2, {16}, 21);
  // a larger output layer than the default init, so sigma and mu vary across rows
  FloatVector p = pi.net().params();
  p *= 8.0f;
  pi.mutable_net().SetParams(p);
  const FloatRows obs = RandomFloatRows(10, 3, 23), eps = RandomFloatRows(10, 2, 29);
  FloatMlpWorkspace ws;
  SquashedSample s;
  pi.Sample(obs, eps, ws, &s);
  const ReferenceSample ref = ReferenceSquashed(pi, pi.net().params().cast<double>(), obs.cast<double>(),
                                                eps.cast<double>());
  for (Eigen::Index i = 0; i < 10; ++i) {
    EXPECT_NEAR(s.log_prob[i], ref.log_prob[i], 1e-4 * std::max(1.0, std::abs(ref.log_prob[i])));
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(s.action(i, j), ref.action(i, j), 1e-5);
    EXPECT_TRUE((s.log_std.array() >= SquashedGaussianPolicy::kLogStdMin).all() &&
                (s.log_std.array() <= SquashedGaussianPolicy::kLogStdMax).all());
  }
}

TEST(SquashedGaussianPolicyTest, LogProbStaysFiniteWhereTanhSaturates) {
  SquashedGaussianPolicy pi(1, 1, {4}, 3);
  FloatRows obs = FloatRows::Zero(1, 1), eps = FloatRows::Constant(1, 1, 1e4f);
  FloatMlpWorkspace ws;
  SquashedSample s;
  pi.Sample(obs, eps, ws, &s);
  EXPECT_EQ(std::abs(s.action(0, 0)), 1.0f);  // tanh rounds to 1 in float
  EXPECT_TRUE(std::isfinite(s.log_prob[0]));
  // log(1 - tanh(u)^2) ~ 2 log 2 - 2 |u| for large |u|
  const double u = s.pre_tanh(0, 0);
  const double expected = -0.5 * 1e8 - s.log_std(0, 0) - 0.5 * std::log(2 * std::numbers::pi) -
                          (2 * std::log(2.0) - 2 * std::abs(u));
  EXPECT_NEAR(s.log_prob[0], expected, 1e-6 * std::abs(expected));
}

TEST(SquashedGaussianPolicyTest, BackwardMatchesFiniteDifferences) {
  SquashedGaussianPolicy pi(3, 2, {12, 12}, 31);
  FloatVector p = pi.net().params();
  p *= 4.0f;
  pi.mutable_net().SetParams(p);
  const FloatRows obs = RandomFloatRows(7, 3, 37), eps = RandomFloatRows(7, 2, 41);
  const FloatRows c = RandomFloatRows(7, 2, 43);  // L = sum c .* a + sum g .* log pi
  const FloatRows g = RandomFloatRows(7, 1, 47);
  FloatMlpWorkspace ws;
  SquashedSample s;
  pi.Sample(obs, eps, ws, &s);
  FloatVector grad;
  pi.Backward(ws, s, c, g.col(0), &grad);
  const Eigen::MatrixXd od = obs.cast<double>(), ed = eps.cast<double>(), cd = c.cast<double>();
  const Eigen::VectorXd gd = g.col(0).cast<double>();
  const auto loss = [&](const Eigen::VectorXd& q) {
    const ReferenceSample r = ReferenceSquashed(pi, q, od, ed);
    return (r.action.array() * cd.array()).sum() + r.log_prob.dot(gd);
  };
  ExpectClose(NumericGradient(loss, pi.net().params().cast<double>()), grad, 5e-5);
}

TEST(ReplayBufferTest, SamplingIsDeterministicAndOnlyReturnsStoredTransitions) {
  ReplayBuffer buffer(4, 1, 1);
  for (int k = 0; k < 6; ++k) {
    // the ring keeps the last four: k = 2..5
    const FloatRows o = FloatRows::Constant(1, 1, static_cast<float>(k));
    buffer.Add(o, FloatRows::Constant(1, 1, 0.1f * k), static_cast<float>(10 * k),
               FloatRows::Constant(1, 1, k + 0.5f), k % 2 == 1);
  }
  EXPECT_EQ(buffer.size(), 4);
  EXPECT_EQ(buffer.added(), 6);
  Rng a(99), b(99);
  ReplayBatch x, y;
  buffer.Sample(200, a, &x);
  buffer.Sample(200, b, &y);
  EXPECT_EQ(x.obs, y.obs);
  EXPECT_EQ(x.reward, y.reward);
  std::vector<int> seen(6, 0);
  for (int i = 0; i < 200; ++i) {
    const int k = static_cast<int>(x.obs(i, 0));
    ASSERT_GE(k, 2);
    ASSERT_LE(k, 5);
    ++seen[k];
    // the row's fields belong together
    EXPECT_FLOAT_EQ(x.act(i, 0), 0.1f * k);
    EXPECT_FLOAT_EQ(x.reward[i], 10.0f * k);
    EXPECT_FLOAT_EQ(x.next_obs(i, 0), k + 0.5f);
    EXPECT_EQ(x.terminal[i], k % 2 == 1 ? 1.0f : 0.0f);
  }
  for (int k = 2; k <= 5; ++k) EXPECT_GT(seen[k], 25) << "transition " << k << " under-sampled";
  // a round trip keeps everything, the next samples included
  ByteWriter w;
  buffer.Save(w);
  ByteReader r(w.bytes());
  const ReplayBuffer back = ReplayBuffer::Load(r);
  Rng c(5), d(5);
  buffer.Sample(50, c, &x);
  back.Sample(50, d, &y);
  EXPECT_EQ(x.obs, y.obs);
  EXPECT_EQ(x.terminal, y.terminal);
  EXPECT_THROW(buffer.Add(FloatRows::Zero(1, 2), FloatRows::Zero(1, 1), 0.f, FloatRows::Zero(1, 1), false),
               InputError);
  EXPECT_THROW(buffer.Add(FloatRows::Zero(1, 1), FloatRows::Zero(1, 1), NAN, FloatRows::Zero(1, 1), false),
               InputError);
}

// a mixed batch: exactly first_n rows from the first buffer, at the top, the rest from the
// second; the same generator gives the same batch; empty parts and bad counts refused
TEST(ReplayBufferTest, MixedBatchesTakeAFixedCountFromEachBuffer) {
  ReplayBuffer demos(3, 1, 1), agent(10, 1, 1);
  for (int k = 0; k < 3; ++k)
    demos.Add(FloatRows::Constant(1, 1, -1.0f - k), FloatRows::Zero(1, 1), 1.0f, FloatRows::Zero(1, 1), false);
  for (int k = 0; k < 10; ++k)
    agent.Add(FloatRows::Constant(1, 1, 1.0f + k), FloatRows::Zero(1, 1), 0.0f, FloatRows::Zero(1, 1), false);
  Rng a(11), b(11);
  ReplayBatch x, y;
  for (const int first_n : {0, 16, 64}) {
    SampleMixed(demos, first_n, agent, 64, a, &x);
    SampleMixed(demos, first_n, agent, 64, b, &y);
    ASSERT_EQ(x.obs.rows(), 64);
    EXPECT_EQ(x.obs, y.obs);
    for (int i = 0; i < 64; ++i) {
      EXPECT_EQ(x.obs(i, 0) < 0, i < first_n) << "row " << i << " of a batch with " << first_n << " demonstrations";
      EXPECT_EQ(x.reward[i], i < first_n ? 1.0f : 0.0f);
    }
  }
  EXPECT_THROW(SampleMixed(demos, 65, agent, 64, a, &x), InputError);
  EXPECT_THROW(SampleMixed(demos, -1, agent, 64, a, &x), InputError);
  EXPECT_THROW(SampleMixed(ReplayBuffer(3, 1, 1), 8, agent, 64, a, &x), InputError);  // empty first part
  EXPECT_NO_THROW(SampleMixed(ReplayBuffer(3, 1, 1), 0, agent, 64, a, &x));        // no row from it
  EXPECT_THROW(SampleMixed(ReplayBuffer(3, 2, 1), 8, agent, 64, a, &x), InputError);  // widths differ
}

TEST(SacTest, TargetsBootstrapTruncationsAndGiveTerminationsTheAbsorbingValue) {
  SacOptions o;
  o.hidden = {8};
  o.gamma = 0.9f;
  o.reward_scale = 2.0f;
  o.absorbing_reward = 0.25f;
  o.initial_alpha = 0.3f;
  Sac sac(2, 1, o, 3);
  ReplayBatch b;
  b.obs = RandomFloatRows(2, 2, 1);
  b.act = FloatRows::Constant(2, 1, 0.2f);
  b.next_obs = RandomFloatRows(2, 2, 2);
  b.reward = FloatVector::Constant(2, 0.5f);
  b.terminal.resize(2);
  b.terminal << 0.0f, 1.0f;  // row 0 a step (or a truncation), row 1 a true termination
  const FloatRows eps = RandomFloatRows(2, 1, 4);
  const FloatVector y = sac.Targets(b, eps);
  // row 0: c r + gamma (min_k Q'_k(s', a') - alpha log pi(a' | s'))
  FloatMlpWorkspace ws;
  SquashedSample s;
  sac.actor().Sample(b.next_obs, eps, ws, &s);
  FloatRows in;
  ConcatColumns(b.next_obs, s.action, &in);
  const float q1 = sac.target_critic(0).Forward(in, ws)(0, 0);
  const float q2 = sac.target_critic(1).Forward(in, ws)(0, 0);
  EXPECT_NEAR(y[0], 2.0f * 0.5f + 0.9f * (std::min(q1, q2) - 0.3f * s.log_prob[0]), 1e-5);
  // row 1: c r + gamma c r_abs / (1 - gamma), whatever the critics say
  EXPECT_NEAR(y[1], 2.0f * 0.5f + 0.9f * 2.0f * 0.25f / 0.1f, 1e-5);
}

TEST(SacTest, CriticsFitTheRewardWithoutDiscount) {
  SacOptions o;
  o.hidden = {32, 32};
  o.gamma = 0.0f;  // y = r: the critics must regress onto the rewards
  o.critic_lr = 3e-3f;
  Sac sac(2, 1, o, 8);
  ReplayBatch b;
  b.obs = RandomFloatRows(16, 2, 9);
  b.act = RandomFloatRows(16, 1, 10, 0.5).array().tanh().matrix();
  b.next_obs = RandomFloatRows(16, 2, 11);
  b.reward = (b.obs.col(0).array().sin() + b.act.col(0).array()).matrix();
  b.terminal = FloatVector::Zero(16);
  Rng rng(12);
  for (int k = 0; k < 1500; ++k) sac.Update(b, rng);
  FloatRows in;
  ConcatColumns(b.obs, b.act, &in);
  FloatMlpWorkspace ws;
  for (int k = 0; k < 2; ++k) {
    const FloatRows q = sac.critic(k).Forward(in, ws);
    EXPECT_LT((q.col(0) - b.reward).cwiseAbs().maxCoeff(), 0.05f) << "critic " << k;
  }
}

TEST(SacTest, ActorClimbsTheCriticOnABandit) {
  // one state, reward 1 - (a - 0.4)^2 from uniformly random stored actions, no discount: the
  // critic learns the parabola and the actor's mean action moves to its peak at 0.4
  SacOptions o;
  o.hidden = {32, 32};
  o.gamma = 0.0f;
  o.batch_size = 64;
  o.initial_alpha = 0.01f;
  o.target_entropy = -4.0f;  // a narrow policy: the mean action is the test
  o.actor_lr = 1e-3f;
  o.critic_lr = 1e-3f;
  Sac sac(1, 1, o, 13);
  ReplayBuffer buffer(2000, 1, 1);
  Rng rng(14);
  for (int k = 0; k < 2000; ++k) {
    const float a = static_cast<float>(2 * Uniform01(rng) - 1);
    buffer.Add(FloatRows::Ones(1, 1), FloatRows::Constant(1, 1, a), 1.0f - (a - 0.4f) * (a - 0.4f),
               FloatRows::Ones(1, 1), true);
  }
  for (int k = 0; k < 3000; ++k) sac.Update(buffer, rng);
  EXPECT_NEAR(sac.MeanAction(FloatRows::Ones(1, 1))(0, 0), 0.4f, 0.05f);
}

TEST(SacTest, TemperatureFollowsTheEntropyTarget) {
  for (const float target : {-8.0f, 3.0f}) {
    SacOptions o;
    o.hidden = {8};
    o.target_entropy = target;
    o.alpha_lr = 0.05f;
    Sac sac(2, 1, o, 17);
    ReplayBatch b;
    b.obs = RandomFloatRows(32, 2, 18);
    b.act = FloatRows::Zero(32, 1);
    b.next_obs = RandomFloatRows(32, 2, 19);
    b.reward = FloatVector::Zero(32);
    b.terminal = FloatVector::Zero(32);
    Rng rng(20);
    for (int k = 0; k < 5; ++k) sac.Update(b, rng);
    // the initial policy's entropy (sigma near e^-1.5, squashed) is between the two targets
    if (target < 0) {
      EXPECT_LT(sac.alpha(), 1.0f);
    } else {
      EXPECT_GT(sac.alpha(), 1.0f);
    }
  }
}

TEST(SacTest, SaveLoadKeepsTheLearnerBitForBit) {
  SacOptions o;
  o.hidden = {8, 8};
  Sac sac(3, 2, o, 21);
  ReplayBatch b;
  b.obs = RandomFloatRows(16, 3, 22);
  b.act = RandomFloatRows(16, 2, 23).array().tanh().matrix();
  b.next_obs = RandomFloatRows(16, 3, 24);
  b.reward = RandomFloatRows(16, 1, 25).col(0);
  b.terminal = FloatVector::Zero(16);
  Rng rng(26);
  sac.Update(b, rng);
  ByteWriter w;
  sac.Save(w);
  ByteReader r(w.bytes());
  Sac back = Sac::Load(r);
  Rng r1(27), r2(27);
  const SacUpdateStats s1 = sac.Update(b, r1), s2 = back.Update(b, r2);
  EXPECT_EQ(s1.critic_loss, s2.critic_loss);
  EXPECT_EQ(s1.actor_loss, s2.actor_loss);
  EXPECT_EQ(sac.actor().net().params(), back.actor().net().params());
  EXPECT_EQ(sac.alpha(), back.alpha());
}

TEST(SacTest, RejectsBadOptions) {
  SacOptions o;
  o.gamma = 1.0f;
  EXPECT_THROW(Sac(2, 1, o, 1), InputError);
  o = SacOptions{};
  o.hidden.clear();
  EXPECT_THROW(Sac(2, 1, o, 1), InputError);
}

}  // namespace
}  // namespace evb::rl
