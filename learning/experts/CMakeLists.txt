# evb_experts: expert training on the true reward (resumable) and demonstration collection, as
# functions the tests call; thin mains for train_expert and collect_demos.
evb_library(experts
  SOURCES
  actor_file.cc
  collect_demos_tool.cc
  demos.cc
  expert_training.cc
  train_expert_tool.cc
  DEPS evb::rl evb::sim evb::cli evb::io
)

foreach(tool train_expert collect_demos)
  add_executable(${tool} ${tool}_main.cc)
  target_link_libraries(${tool} PRIVATE evb::experts)
  evb_set_warnings(${tool})
endforeach()
