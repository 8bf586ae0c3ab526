# evb_workers: rollout workers, clients of reward_server, and the rollout wire they share with
# the learner (codec, URLs and channels); rollout_worker is a thin main around the tool function.
evb_library(workers
  SOURCES
  rollout_endpoints.cc
  rollout_worker.cc
  rollout_worker_tool.cc
  server_reward_source.cc
  wire.cc
  DEPS evb::rl evb::sim evb::client evb::cli evb::lcmtypes evb::protocol
)

add_executable(rollout_worker rollout_worker_main.cc)
target_link_libraries(rollout_worker PRIVATE evb::workers)
evb_set_warnings(rollout_worker)
