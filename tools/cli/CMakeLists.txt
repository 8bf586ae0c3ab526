# evb_cli: what every program shares: the command-line frame on CLI11, JSON output on
# nlohmann-json, child processes.
evb_library(cli SOURCES flags.cc json.cc child_process.cc
  DEPS evb::base CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb)
