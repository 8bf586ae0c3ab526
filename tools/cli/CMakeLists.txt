# evb_cli: what every program shares: flags, JSON output, child processes.
evb_library(cli SOURCES args.cc child_process.cc DEPS evb::base)
