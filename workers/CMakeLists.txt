# evb_workers: rollout workers that are clients of reward_server, and the learner's side that
# drives them over LCM (wire codec, worker, pool, server check); rollout_worker and
# train_imitation are thin mains around the tool functions.
evb_library(workers
  SOURCES
  learner_run.cc
  rollout_endpoints.cc
  rollout_pool.cc
  rollout_worker.cc
  rollout_worker_tool.cc
  server_check.cc
  train_imitation_tool.cc
  wire.cc
  DEPS evb::rl evb::sim evb::client evb::client_tools evb::tools evb::lcmtypes evb::protocol
)

foreach(tool rollout_worker train_imitation)
  add_executable(${tool} ${tool}_main.cc)
  target_link_libraries(${tool} PRIVATE evb::workers)
  evb_set_warnings(${tool})
endforeach()
