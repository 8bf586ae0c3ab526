# evb_client: RewardClient, the C++ client of reward_server (sync/async scoring, deadlines,
# retries, duplicate suppression, bounded in-flight requests).
evb_library(client SOURCES reward_client.cc sharded_client.cc DEPS evb::core evb::lcmtypes evb::protocol Threads::Threads)
