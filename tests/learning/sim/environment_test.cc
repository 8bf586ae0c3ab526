// Observation layout, reward terms, health checks, termination / truncation, reset noise,
// determinism, input errors and MuJoCo warnings of the three environments.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>
#include <thread>

#include "core/base/check.h"
#include "learning/sim/locomotion.h"
#include "core/base/random.h"

namespace evb::sim {
namespace {

using Eigen::VectorXd;

VectorXd Vec(std::initializer_list<double> values) {
  VectorXd v(static_cast<Eigen::Index>(values.size()));
  int i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

// A standing Hopper / Walker2d state: qpos0 = (0, 1.25, 0, ...), at rest.
VectorXd Standing(const MujocoEnvironment& env) {
  return Eigen::Map<const VectorXd>(env.model().qpos0, env.model().nq);
}

TEST(SimEnvironment, HopperObservationIsQposWithoutXAndClippedQvel) {
  Hopper env;
  const VectorXd qpos = Vec({0.3, 1.2, 0.05, -0.1, -0.2, 0.1});
  const VectorXd qvel = Vec({1, -0.5, 12, -20, 3, 0.1});
  const VectorXd obs = env.SetState(qpos, qvel);
  EXPECT_EQ(obs, Vec({1.2, 0.05, -0.1, -0.2, 0.1, 1, -0.5, 10, -10, 3, 0.1}));
  EXPECT_EQ(env.qpos(), qpos);
  EXPECT_EQ(env.qvel(), qvel);  // the state itself is not clipped
}

TEST(SimEnvironment, Walker2dObservationClipsAndHalfCheetahDoesNot) {
  Walker2d walker;
  VectorXd qpos = Standing(walker);
  qpos[0] = 2.0;
  VectorXd qvel = VectorXd::Zero(9);
  qvel[4] = 15;
  qvel[8] = -11;
  VectorXd obs = walker.SetState(qpos, qvel);
  ASSERT_EQ(obs.size(), 17);
  EXPECT_EQ(obs.head(8), qpos.tail(8));
  EXPECT_EQ(obs[8 + 4], 10.0);
  EXPECT_EQ(obs[8 + 8], -10.0);

  HalfCheetah cheetah;
  qpos = VectorXd::LinSpaced(9, 0.1, 0.9);
  qvel = VectorXd::LinSpaced(9, -20, 20);
  obs = cheetah.SetState(qpos, qvel);
  ASSERT_EQ(obs.size(), 17);
  EXPECT_EQ(obs.head(8), qpos.tail(8));
  EXPECT_EQ(obs.tail(9), qvel);
}

TEST(SimEnvironment, SetStateFromObservationRefusesClippedVelocities) {
  Hopper env;
  VectorXd obs = env.SetState(Standing(env), VectorXd::Constant(6, 0.5));
  env.SetStateFromObservation(obs, 3.0);
  EXPECT_EQ(env.qpos()[0], 3.0);
  EXPECT_EQ(env.qpos().tail(5), obs.head(5));
  EXPECT_EQ(env.qvel(), obs.tail(6));
  obs[7] = 10.0;  // clipped
  EXPECT_THROW(env.SetStateFromObservation(obs), InputError);
  EXPECT_THROW(env.SetStateFromObservation(obs.head(10)), InputError);
  HalfCheetah cheetah;
  VectorXd fast = VectorXd::Zero(17);
  fast[8] = 15.0;  // HalfCheetah observations are not clipped: this is the state
  cheetah.SetStateFromObservation(fast);
  EXPECT_EQ(cheetah.qvel()[0], 15.0);
}

TEST(SimEnvironment, HopperRewardTermsAndRawActionControlCost) {
  Hopper a, b;
  VectorXd qvel = VectorXd::Zero(6);
  qvel[0] = 1.0;
  a.SetState(Standing(a), qvel);
  b.SetState(Standing(b), qvel);
  const VectorXd big = Vec({3.0, -2.0, 0.5});
  const VectorXd clipped = Vec({1.0, -1.0, 0.5});
  const StepResult ra = a.Step(big);
  const StepResult rb = b.Step(clipped);
  // the simulator sees the clipped action: the same next state bit for bit
  EXPECT_EQ(ra.observation, rb.observation);
  // forward term from the rootx displacement over dt = 0.008
  EXPECT_DOUBLE_EQ(a.last_reward_terms().forward, a.qpos()[0] / 0.008);
  EXPECT_GT(a.last_reward_terms().forward, 0.5);  // moving forward at ~1 m/s
  EXPECT_EQ(a.last_reward_terms().healthy, 1.0);
  // the control cost uses the action as given: 1e-3 * (9 + 4 + 0.25) vs 1e-3 * (1 + 1 + 0.25)
  EXPECT_DOUBLE_EQ(a.last_reward_terms().ctrl_cost, 1e-3 * 13.25);
  EXPECT_DOUBLE_EQ(b.last_reward_terms().ctrl_cost, 1e-3 * 2.25);
  EXPECT_DOUBLE_EQ(ra.reward, a.last_reward_terms().forward + 1.0 - 1e-3 * 13.25);
  EXPECT_NEAR(rb.reward - ra.reward, 1e-3 * 11.0, 1e-12);
  EXPECT_FALSE(ra.terminated);
  EXPECT_FALSE(ra.truncated);
}

TEST(SimEnvironment, HalfCheetahRewardHasNoHealthyTermAndWeight0_1) {
  HalfCheetah env;
  env.Reset(3);
  const double x0 = env.qpos()[0];
  const VectorXd action = Vec({0.5, -0.5, 1.5, 0, 0, -2});
  const StepResult r = env.Step(action);
  const double forward = (env.qpos()[0] - x0) / 0.05;
  EXPECT_DOUBLE_EQ(env.last_reward_terms().forward, forward);
  EXPECT_EQ(env.last_reward_terms().healthy, 0.0);
  EXPECT_DOUBLE_EQ(r.reward, forward - 0.1 * action.squaredNorm());
}

TEST(SimEnvironment, HopperHealthCheckBoundariesAreStrict) {
  Hopper env;
  const VectorXd q0 = Standing(env);
  const VectorXd v0 = VectorXd::Zero(6);
  auto healthy = [&](VectorXd q, VectorXd v) {
    env.SetState(q, v);
    return env.IsHealthy();
  };
  EXPECT_TRUE(healthy(q0, v0));
  VectorXd q = q0;
  q[1] = 0.7;
  EXPECT_FALSE(healthy(q, v0));  // z > 0.7
  q[1] = 0.7001;
  EXPECT_TRUE(healthy(q, v0));
  q = q0;
  q[2] = 0.2;
  EXPECT_FALSE(healthy(q, v0));  // |angle| < 0.2
  q[2] = -0.2;
  EXPECT_FALSE(healthy(q, v0));
  q[2] = 0.19;
  EXPECT_TRUE(healthy(q, v0));
  q = q0;
  q[0] = 500;  // x is not part of state_vector()[2:]
  EXPECT_TRUE(healthy(q, v0));
  q = q0;
  q[3] = -100;  // |qpos[2:]| < 100
  EXPECT_FALSE(healthy(q, v0));
  VectorXd v = v0;
  v[0] = 100;  // all of qvel, unclipped, |v| < 100
  EXPECT_FALSE(healthy(q0, v));
  v[0] = 99.9;
  EXPECT_TRUE(healthy(q0, v));
}

TEST(SimEnvironment, Walker2dHealthCheckBoundaries) {
  Walker2d env;
  const VectorXd q0 = Standing(env);
  const VectorXd v0 = VectorXd::Zero(9);
  auto healthy = [&](double z, double angle) {
    VectorXd q = q0;
    q[1] = z;
    q[2] = angle;
    env.SetState(q, v0);
    return env.IsHealthy();
  };
  EXPECT_TRUE(healthy(1.25, 0));
  EXPECT_FALSE(healthy(0.8, 0));
  EXPECT_TRUE(healthy(0.81, 0));
  EXPECT_FALSE(healthy(2.0, 0));
  EXPECT_TRUE(healthy(1.99, 0));
  EXPECT_FALSE(healthy(1.25, 1.0));
  EXPECT_FALSE(healthy(1.25, -1.0));
  EXPECT_TRUE(healthy(1.25, 0.99));
  VectorXd v = v0;
  v[3] = 500;  // Walker2d has no velocity bound
  env.SetState(q0, v);
  EXPECT_TRUE(env.IsHealthy());
}

TEST(SimEnvironment, UnhealthyStepTerminatesPaysTheHealthyRewardAndEndsTheEpisode) {
  Hopper env;
  VectorXd q = Standing(env);
  q[1] = 0.6;  // below the healthy height
  env.SetState(q, VectorXd::Zero(6));
  const StepResult r = env.Step(VectorXd::Zero(3));
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(env.last_reward_terms().healthy, 1.0);  // v2-v4: paid on the terminal step too
  EXPECT_DOUBLE_EQ(r.reward, env.last_reward_terms().forward + 1.0);
  EXPECT_THROW(env.Step(VectorXd::Zero(3)), std::logic_error);
  env.Reset(0);
  EXPECT_NO_THROW(env.Step(VectorXd::Zero(3)));

  HalfCheetah cheetah;
  VectorXd upside_down = VectorXd::Zero(9);
  upside_down[2] = 3.0;
  cheetah.SetState(upside_down, VectorXd::Zero(9));
  EXPECT_FALSE(cheetah.Step(VectorXd::Zero(6)).terminated);  // never terminates
}

TEST(SimEnvironment, TruncatesAfter1000Steps) {
  HalfCheetah env;
  env.Reset(5);
  for (int t = 1; t <= 1000; ++t) {
    const StepResult r = env.Step(VectorXd::Zero(6));
    ASSERT_EQ(env.elapsed_steps(), t);
    ASSERT_FALSE(r.terminated);
    ASSERT_EQ(r.truncated, t == 1000) << t;
  }
  EXPECT_THROW(env.Step(VectorXd::Zero(6)), std::logic_error);
  env.Reset(6);
  EXPECT_EQ(env.elapsed_steps(), 0);
  EXPECT_FALSE(env.Step(VectorXd::Zero(6)).truncated);
}

TEST(SimEnvironment, StepBeforeResetIsAnError) {
  Walker2d env;
  EXPECT_THROW(env.Step(VectorXd::Zero(6)), std::logic_error);
}

TEST(SimEnvironment, ResetNoiseMatchesGym) {
  Hopper hopper;
  const VectorXd q0 = Standing(hopper);
  double max_q = 0, max_v = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    hopper.Reset(seed);
    const VectorXd dq = hopper.qpos() - q0;
    const VectorXd v = hopper.qvel();
    ASSERT_TRUE((dq.array().abs() <= 5e-3).all());
    ASSERT_TRUE((v.array().abs() <= 5e-3).all());
    max_q = std::max(max_q, dq.cwiseAbs().maxCoeff());
    max_v = std::max(max_v, v.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(max_q, 4.9e-3);  // uniform on the whole interval
  EXPECT_GT(max_v, 4.9e-3);

  HalfCheetah cheetah;
  double sum = 0, sum2 = 0, max_dq = 0;
  int n = 0;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    cheetah.Reset(seed);
    max_dq = std::max(max_dq, cheetah.qpos().cwiseAbs().maxCoeff());
    ASSERT_TRUE((cheetah.qpos().array().abs() <= 0.1).all());
    for (double v : cheetah.qvel()) {
      sum += v;
      sum2 += v * v;
      ++n;
    }
  }
  EXPECT_GT(max_dq, 0.099);
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.01);  // 3600 draws: std error of the mean 0.0017
  EXPECT_NEAR(sd, 0.1, 0.005);   // std error of the sd ~0.0012
}

// One episode of up to `steps` steps with actions from a seeded generator (some outside [-1, 1]).
std::vector<StepResult> Rollout(Environment& env, uint64_t seed, int steps, VectorXd* first_obs) {
  *first_obs = env.Reset(seed);
  std::mt19937_64 rng(seed + 1000);
  std::vector<StepResult> out;
  VectorXd a(env.act_dim());
  for (int t = 0; t < steps; ++t) {
    for (int j = 0; j < a.size(); ++j) a[j] = Uniform(rng, -1.5, 1.5);
    out.push_back(env.Step(a));
    if (out.back().terminated || out.back().truncated) break;
  }
  return out;
}

TEST(SimEnvironment, SameSeedSameTrajectoryBitForBit) {
  for (const auto& name : EnvironmentNames()) {
    auto a = MakeEnvironment(name);
    auto b = MakeEnvironment(name);
    VectorXd oa, ob, oc;
    Rollout(*b, 99, 50, &ob);  // b has simulated something else before
    const auto ra = Rollout(*a, 7, 300, &oa);
    const auto rb = Rollout(*b, 7, 300, &ob);
    ASSERT_EQ(oa, ob) << name;
    ASSERT_EQ(ra.size(), rb.size()) << name;
    ASSERT_GE(ra.size(), 5u) << name;
    for (size_t t = 0; t < ra.size(); ++t) {
      ASSERT_EQ(ra[t].observation, rb[t].observation) << name << " step " << t;
      ASSERT_EQ(ra[t].reward, rb[t].reward) << name << " step " << t;
      ASSERT_EQ(ra[t].terminated, rb[t].terminated);
    }
    Rollout(*a, 8, 1, &oc);
    EXPECT_NE(oa, oc) << name << ": another seed, other noise";
  }
}

TEST(SimEnvironment, InstancesOnThreadsShareTheModelAndAgreeWithSequentialRuns) {
  Walker2d reference;
  VectorXd o;
  const auto expected = Rollout(reference, 11, 200, &o);
  std::vector<std::vector<StepResult>> got(2);
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i) {
    threads.emplace_back([&, i] {
      Walker2d env;
      VectorXd first;
      got[i] = Rollout(env, 11, 200, &first);
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& g : got) {
    ASSERT_EQ(g.size(), expected.size());
    for (size_t t = 0; t < g.size(); ++t) ASSERT_EQ(g[t].observation, expected[t].observation);
  }
}

TEST(SimEnvironment, BadActionsAreInputErrorsAndLeaveTheEpisodeRunning) {
  Hopper env;
  env.Reset(1);
  EXPECT_THROW(env.Step(VectorXd::Zero(2)), InputError);
  EXPECT_THROW(env.Step(VectorXd::Zero(4)), InputError);
  EXPECT_THROW(env.Step(Vec({0, std::numeric_limits<double>::quiet_NaN(), 0})), InputError);
  EXPECT_THROW(env.Step(Vec({std::numeric_limits<double>::infinity(), 0, 0})), InputError);
  EXPECT_EQ(env.elapsed_steps(), 0);
  EXPECT_NO_THROW(env.Step(VectorXd::Zero(3)));
  EXPECT_THROW(env.SetState(VectorXd::Zero(5), VectorXd::Zero(6)), InputError);
  VectorXd q = Standing(env);
  q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(env.SetState(q, VectorXd::Zero(6)), InputError);
}

TEST(SimEnvironment, MujocoWarningIsAnErrorNamingIt) {
  std::filesystem::remove("MUJOCO_LOG.TXT");
  Hopper env;
  VectorXd v = VectorXd::Zero(6);
  v[2] = 1e11;  // beyond MuJoCo's 1e10 bound: mj_step would warn and silently reset the data
  env.SetState(Standing(env), v);
  try {
    env.Step(VectorXd::Zero(3));
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("mjWARN_BADQVEL"), std::string::npos) << what;
    EXPECT_NE(what.find("Hopper"), std::string::npos) << what;
  }
  EXPECT_THROW(env.Step(VectorXd::Zero(3)), std::logic_error);  // the episode is over
  EXPECT_FALSE(std::filesystem::exists("MUJOCO_LOG.TXT"));      // nothing printed or logged
  env.Reset(0);
  EXPECT_NO_THROW(env.Step(VectorXd::Zero(3)));

  // a huge but in-range velocity: the accelerations go bad, never a quiet reset
  HalfCheetah cheetah;
  VectorXd fast = VectorXd::Zero(9);
  fast[5] = 1e9;
  cheetah.SetState(VectorXd::Zero(9), fast);
  try {
    cheetah.Step(VectorXd::Zero(6));
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("mjWARN_BADQACC"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace evb::sim
