# evb_rl: Gaussian MLP policies, value functions, GAE, TRPO, PPO, behaviour cloning, rollouts and the
# training loop, programmed against sim/environment.h (no MuJoCo dependency).
evb_library(rl
  SOURCES
  agent.cc
  behavior_cloning.cc
  csv_log.cc
  gae.cc
  gaussian_policy.cc
  observation_normalizer.cc
  policy_updater.cc
  ppo.cc
  random.cc
  rollout.cc
  trainer.cc
  trpo.cc
  value_function.cc
  DEPS evb::base evb::nn evb::io Eigen3::Eigen
)
