# evb_imitation: imitation-learning runs end to end (fit, serve, train, summarise); imitate is a
# thin main around the tool function.
evb_library(imitation
  SOURCES
  imitate_tool.cc
  server_process.cc
  DEPS evb::learner evb::off_policy evb::workers evb::core evb::io evb::sim evb::cli evb::protocol evb::tools
)

add_executable(imitate imitate_main.cc)
target_link_libraries(imitate PRIVATE evb::imitation)
evb_set_warnings(imitate)
