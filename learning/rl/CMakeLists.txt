# evb_rl: Gaussian MLP policies, value functions, GAE, TRPO, PPO, behaviour cloning, rollouts and the
# training loop, and SAC (float32 networks, replay buffer, its off-policy loop), programmed against
# learning/sim/environment.h (no MuJoCo dependency).
evb_library(rl
  SOURCES
  agent.cc
  behavior_cloning.cc
  csv_log.cc
  float_adam.cc
  float_mlp.cc
  gae.cc
  gaussian_policy.cc
  learner_factory.cc
  observation_normalizer.cc
  policy_updater.cc
  ppo.cc
  replay_buffer.cc
  rollout.cc
  sac.cc
  sac_trainer.cc
  squashed_gaussian_policy.cc
  trainer.cc
  trpo.cc
  value_function.cc
  DEPS evb::base evb::nn evb::io Eigen3::Eigen
)
