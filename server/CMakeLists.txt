# evb_server: the reward server's request path (decode, validate, score) and model store.
evb_library(server SOURCES model_store.cc request_handler.cc reward_server.cc
  DEPS evb::core evb::io evb::lcmtypes TBB::tbb Threads::Threads)
