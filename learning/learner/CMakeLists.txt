# evb_learner: the learner's side of rollouts: the pool that drives rollout workers over LCM, the
# check that a reward server is up, and the training run; train_imitation is its thin main.
evb_library(learner
  SOURCES
  learner_run.cc
  rollout_pool.cc
  server_check.cc
  train_imitation_tool.cc
  DEPS evb::workers evb::rl evb::sim evb::cli evb::io evb::lcmtypes evb::protocol
)

add_executable(train_imitation train_imitation_main.cc)
target_link_libraries(train_imitation PRIVATE evb::learner)
evb_set_warnings(train_imitation)

# evb_off_policy: the off-policy (SAC) learner's run, in process, with rewards from a fitted model;
# train_sac is its thin main (imitate --algo sac calls RunOffPolicy too).
evb_library(off_policy
  SOURCES
  model_reward_source.cc
  off_policy_run.cc
  train_sac_tool.cc
  DEPS evb::learner evb::rl evb::sim evb::core evb::cli evb::io
)

add_executable(train_sac train_sac_main.cc)
target_link_libraries(train_sac PRIVATE evb::off_policy)
evb_set_warnings(train_sac)
