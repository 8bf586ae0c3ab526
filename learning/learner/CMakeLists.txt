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
