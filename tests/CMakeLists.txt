include(GoogleTest)
# the test binaries in build/tests/ (the programs they run are in build/bin/)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# evb_add_test(name source... [LABEL label]): one GoogleTest binary, discovered into ctest.
function(evb_add_test name)
  cmake_parse_arguments(ARG "" "LABEL" "" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE evb::core evb::io evb::nn GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE EVB_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                             EVB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  evb_set_warnings(${name})
  if(ARG_LABEL)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS ${ARG_LABEL})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  endif()
endfunction()

evb_add_test(serialize_test core/base/serialize_test.cc)
evb_add_test(student_t_test core/student_t_test.cc)
evb_add_test(metrics_test core/metrics_test.cc)
evb_add_test(fast_math_test core/fast_math_test.cc)
evb_add_test(kernels_test core/kernels/triangular_row_norms_test.cc core/kernels/row_projection_test.cc
             core/kernels/gaussian_sums_test.cc)
evb_add_test(npy_test core/io/npy_test.cc)
evb_add_test(model_file_test core/model_file_test.cc)
evb_add_test(sieve_test core/estimators/sieve_test.cc)
evb_add_test(ij_forest_test core/estimators/ij_forest_test.cc)
evb_add_test(ntk_test core/estimators/ntk_test.cc)
evb_add_test(kde_test core/estimators/kde_test.cc)
evb_add_test(red_test core/estimators/red_test.cc)
evb_add_test(mlp_test core/nn/mlp_test.cc core/nn/mlp_float32_test.cc)
evb_add_test(separation_test core/separation_test.cc)
evb_add_test(fit_test core/fit_test.cc)

evb_add_test(reward_tools_test tools/reward_tools_test.cc)
target_link_libraries(reward_tools_test PRIVATE evb::tools evb::client_tools)
evb_add_test(cli_test tools/cli/flags_test.cc)
target_link_libraries(cli_test PRIVATE evb::cli)

evb_add_test(wire_types_test lcmtypes/wire_types_test.cc)
target_link_libraries(wire_types_test PRIVATE evb::lcmtypes)

evb_add_test(request_handler_test server/request_handler_test.cc)
target_link_libraries(request_handler_test PRIVATE evb::server)
evb_add_test(reward_server_test server/reward_server_test.cc)
target_link_libraries(reward_server_test PRIVATE evb::server)
evb_add_test(row_independence_test core/row_independence_test.cc)

evb_add_test(rl_parts_test learning/rl/policy_test.cc learning/rl/normalizer_test.cc learning/rl/gae_test.cc learning/rl/value_function_test.cc)
target_link_libraries(rl_parts_test PRIVATE evb::rl)
evb_add_test(rl_learners_test learning/rl/trpo_test.cc learning/rl/ppo_test.cc learning/rl/behavior_cloning_test.cc)
target_link_libraries(rl_learners_test PRIVATE evb::rl)
evb_add_test(rl_training_test learning/rl/rollout_test.cc learning/rl/trainer_test.cc)
target_link_libraries(rl_training_test PRIVATE evb::rl)
evb_add_test(rl_sac_test learning/rl/sac_test.cc learning/rl/sac_trainer_test.cc)
target_link_libraries(rl_sac_test PRIVATE evb::rl)
evb_add_test(off_policy_run_test learning/learner/off_policy_run_test.cc)
target_link_libraries(off_policy_run_test PRIVATE evb::off_policy)
evb_add_test(scheduler_test server/scheduler_test.cc server/concurrency_meter_test.cc server/metrics_test.cc server/tenants_server_test.cc
             server/reply_lanes_test.cc)
target_link_libraries(scheduler_test PRIVATE evb::server)
evb_add_test(batcher_test server/batcher_test.cc)
target_link_libraries(batcher_test PRIVATE evb::server)
evb_add_test(thread_priority_test server/thread_priority_test.cc server/log_line_test.cc server/latency_window_test.cc)
target_link_libraries(thread_priority_test PRIVATE evb::server)

evb_add_test(sim_model_test learning/sim/model_test.cc)
target_link_libraries(sim_model_test PRIVATE evb::sim)
evb_add_test(sim_environment_test learning/sim/environment_test.cc)
target_link_libraries(sim_environment_test PRIVATE evb::sim)
evb_add_test(sim_fidelity_test learning/sim/fidelity_test.cc)
target_link_libraries(sim_fidelity_test PRIVATE evb::sim evb::sim_tools)
evb_add_test(reward_client_test client/reward_client_test.cc client/piece_sizer_test.cc client/buffer_pool_test.cc client/sharded_client_test.cc
             client/reply_port_test.cc)
target_link_libraries(reward_client_test PRIVATE evb::client)

# integration: the server as a separate process over real UDP multicast (skips without it)
evb_add_test(reward_server_udp_test integration/reward_server_udp_test.cc LABEL integration)
target_link_libraries(reward_server_udp_test PRIVATE evb::client evb::protocol evb::lcmtypes)
add_dependencies(reward_server_udp_test reward_server reward_client reward_load reward_status fault_relay)

evb_add_test(fault_relay_test tools/fault_relay_test.cc)
target_link_libraries(fault_relay_test PRIVATE evb::client_tools)
evb_add_test(experts_test learning/experts/expert_tools_test.cc)
target_link_libraries(experts_test PRIVATE evb::experts)
evb_add_test(shards_test protocol/shards_test.cc)
target_link_libraries(shards_test PRIVATE evb::protocol)
evb_add_test(auth_test protocol/auth_test.cc)
target_link_libraries(auth_test PRIVATE evb::protocol)
evb_add_test(auth_server_test server/auth_server_test.cc)
target_link_libraries(auth_server_test PRIVATE evb::server evb::client)
evb_add_test(endpoints_test protocol/endpoints_test.cc protocol/udp_buffers_test.cc protocol/publisher_test.cc
              protocol/lcm_datagrams_test.cc protocol/udpm_sender_test.cc)
target_link_libraries(endpoints_test PRIVATE evb::protocol)
add_subdirectory(fuzz)

evb_add_test(workers_wire_test learning/workers/wire_test.cc)
target_link_libraries(workers_wire_test PRIVATE evb::workers)
evb_add_test(rollout_workers_test learning/workers/rollout_workers_test.cc)
target_link_libraries(rollout_workers_test PRIVATE evb::learner evb::server)
# integration: reward_server, rollout_worker and train_imitation as processes over real UDP
evb_add_test(rollout_worker_udp_test learning/workers/rollout_worker_udp_test.cc LABEL integration)
target_link_libraries(rollout_worker_udp_test PRIVATE evb::learner)
add_dependencies(rollout_worker_udp_test reward_server rollout_worker train_imitation)
evb_add_test(wire_decode_test protocol/wire_decode_test.cc)
target_link_libraries(wire_decode_test PRIVATE evb::protocol)
evb_add_test(channel_test protocol/channel_test.cc protocol/message_layouts_test.cc)
target_link_libraries(channel_test PRIVATE evb::protocol)

# integration: imitate end to end (fit, its own reward_server, a spawned worker, kill and resume)
evb_add_test(imitate_test learning/imitation/imitate_test.cc LABEL integration)
target_link_libraries(imitate_test PRIVATE evb::imitation)
add_dependencies(imitate_test imitate reward_server rollout_worker)
# the results report (scripts/imitation_report.py) on a fixture grid
add_test(NAME imitation_report_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/learning/imitation/report_test.py
                                            ${PROJECT_SOURCE_DIR})
set_tests_properties(imitation_report_test PROPERTIES TIMEOUT 120)
# the experiment runner (scripts/imitation_grid.py) with a stand-in for imitate
add_test(NAME imitation_grid_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/learning/imitation/grid_test.py
                                          ${PROJECT_SOURCE_DIR})
set_tests_properties(imitation_grid_test PROPERTIES TIMEOUT 120)
# integration: loss between network namespaces by nftables (needs root, ip netns, nft; else skipped)
add_test(NAME netns_loss_test COMMAND bash ${PROJECT_SOURCE_DIR}/tests/integration/netns_loss_test.sh
                                      ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/data)
set_tests_properties(netns_loss_test PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 LABELS integration)
# integration: the sharded multi-host layout in network namespaces (needs root and ip netns, else skipped)
add_test(NAME netns_shards_test COMMAND bash ${PROJECT_SOURCE_DIR}/tests/integration/netns_shards_test.sh
                                        ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/data)
set_tests_properties(netns_shards_test PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 LABELS integration)
# integration: what each host receives in the one-group and the per-host layout (root and ip netns, else skipped)
add_test(NAME netns_host_traffic_test COMMAND bash ${PROJECT_SOURCE_DIR}/tests/integration/netns_host_traffic_test.sh
                                              ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/data)
set_tests_properties(netns_host_traffic_test PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 LABELS integration)

# bench/report.py's half-load median and the KDE's bound by its exps, on made-up records
add_test(NAME bench_report_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/bench/report_test.py
                                        ${PROJECT_SOURCE_DIR})
set_tests_properties(bench_report_test PROPERTIES TIMEOUT 60)
# bench/sched_blame.py's charging of a wake-up delay to what ran meanwhile, on a made-up timehist
add_test(NAME sched_blame_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/bench/sched_blame_test.py
                                       ${PROJECT_SOURCE_DIR})
set_tests_properties(sched_blame_test PROPERTIES TIMEOUT 60)
# the soak's verdict (scripts/soak_summary.py) on a made-up run
add_test(NAME soak_summary_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/scripts/soak_summary_test.py
                                        ${PROJECT_SOURCE_DIR})
set_tests_properties(soak_summary_test PROPERTIES TIMEOUT 60)
# the tuning runs' learning curves (scripts/sac_tuning_curves.py) on made-up runs
add_test(NAME sac_tuning_curves_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/scripts/sac_tuning_curves_test.py
                                             ${PROJECT_SOURCE_DIR})
set_tests_properties(sac_tuning_curves_test PROPERTIES TIMEOUT 60)
# the tuning runs' table (scripts/sac_tuning_table.py) on made-up runs
add_test(NAME sac_tuning_table_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/scripts/sac_tuning_table_test.py
                                            ${PROJECT_SOURCE_DIR})
set_tests_properties(sac_tuning_table_test PROPERTIES TIMEOUT 60)
# the traffic model of docs/scaling.md (scripts/traffic_model.py) against lcm-gen's encoder
add_test(NAME traffic_model_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/scripts/traffic_model_test.py
                                         ${PROJECT_SOURCE_DIR})
set_tests_properties(traffic_model_test PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77)

# the layering rules of docs/architecture.md over the sources' #include lines (and the one random source)
add_test(NAME layout_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/layout/check_layout_test.py
                                  ${PROJECT_SOURCE_DIR})
set_tests_properties(layout_test PROPERTIES TIMEOUT 60)

# the Python package (python/, tests/python): pytest with the build's evb module and programs
if(EVB_BUILD_PYTHON)
  add_test(NAME python_test COMMAND /usr/bin/python3 -m pytest ${PROJECT_SOURCE_DIR}/tests/python -q
                                    -p no:cacheprovider)
  set_tests_properties(python_test PROPERTIES TIMEOUT 900 LABELS integration
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;EVB_BUILD_DIR=${PROJECT_BINARY_DIR}")
endif()
# integration: reward traffic recorded by lcm-logger, replayed by lcm-logplayer at a fresh server
# (answered bit for bit), and decoded by the Java types where they were built (skipped without
# multicast or the LCM tools)
add_test(NAME lcm_log_replay_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/integration/lcm_log_replay_test.py
                                          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(lcm_log_replay_test PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 LABELS integration)
