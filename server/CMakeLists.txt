# evb_server: the reward server's request path (decode, validate, score), model store and LCM
# loop; reward_server is the thin main around RunRewardServer.
# the Prometheus text endpoint (--metrics-port): Debian's prometheus-cpp-dev, pull exposer
find_package(prometheus-cpp CONFIG REQUIRED)
evb_library(server SOURCES batcher.cc scheduler.cc latency_window.cc metrics.cc model_store.cc reply_lanes.cc
                           request_handler.cc reward_server.cc server_app.cc thread_priority.cc
  DEPS evb::core evb::io evb::lcmtypes evb::protocol evb::cli prometheus-cpp::pull TBB::tbb Threads::Threads)

add_executable(reward_server reward_server_main.cc)
target_link_libraries(reward_server PRIVATE evb::server)
evb_set_warnings(reward_server)
