# evb_tools: the command-line tools as functions (tests call them in-process); thin mains.
evb_library(tools
  SOURCES
  fit_flags.cc
  reward_fit_tool.cc
  reward_score_tool.cc
  support_eval_tool.cc
  DEPS evb::core evb::io evb::cli
)

foreach(tool reward_fit reward_score support_eval)
  add_executable(${tool} ${tool}_main.cc)
  target_link_libraries(${tool} PRIVATE evb::tools)
  evb_set_warnings(${tool})
endforeach()

# evb_client_tools: the tools that talk to a running reward_server over LCM.
evb_library(client_tools
  SOURCES
  fault_relay.cc
  fault_relay_tool.cc
  reward_client_tool.cc
  reward_load_tool.cc
  reward_shard_tool.cc
  reward_status_tool.cc
  DEPS evb::tools evb::client evb::lcmtypes evb::protocol
)

foreach(tool reward_client reward_load reward_status reward_shard fault_relay)
  add_executable(${tool} ${tool}_main.cc)
  target_link_libraries(${tool} PRIVATE evb::client_tools)
  evb_set_warnings(${tool})
endforeach()
