# evb_tools: the command-line tools as functions (tests call them in-process); thin mains.
add_library(evb_tools
  args.cc
  reward_fit_tool.cc
  reward_score_tool.cc
  support_eval_tool.cc
)
add_library(evb::tools ALIAS evb_tools)
target_include_directories(evb_tools PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(evb_tools PUBLIC cxx_std_20)
target_link_libraries(evb_tools PUBLIC evb::core evb::io)
evb_set_warnings(evb_tools)

foreach(tool reward_fit reward_score support_eval)
  add_executable(${tool} ${tool}_main.cc)
  target_link_libraries(${tool} PRIVATE evb::tools)
  evb_set_warnings(${tool})
endforeach()
