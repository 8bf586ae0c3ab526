# evb_client: RewardClient, the C++ client of reward_server (sync/async scoring, deadlines,
# retries, duplicate suppression, bounded in-flight requests), the sharded client and the
# connection flags every client program shares, and the status as JSON (reward_status, evb.status).
evb_library(client SOURCES reward_client.cc sharded_client.cc client_options.cc piece_sizer.cc reply_port.cc status_json.cc
  DEPS evb::core evb::lcmtypes evb::protocol evb::cli Threads::Threads)
