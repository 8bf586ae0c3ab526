include(GoogleTest)

# evb_add_test(name source...): one GoogleTest binary, discovered into ctest.
function(evb_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE evb::core evb::io evb::nn GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE EVB_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                             EVB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  evb_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

evb_add_test(serialize_test core/serialize_test.cc)
evb_add_test(student_t_test core/student_t_test.cc)
evb_add_test(metrics_test core/metrics_test.cc)
evb_add_test(npy_test io/npy_test.cc)
evb_add_test(model_file_test io/model_file_test.cc)
evb_add_test(sieve_test core/estimators/sieve_test.cc)
evb_add_test(ij_forest_test core/estimators/ij_forest_test.cc)
evb_add_test(ntk_test core/estimators/ntk_test.cc)
evb_add_test(kde_test core/estimators/kde_test.cc)
evb_add_test(red_test core/estimators/red_test.cc)
evb_add_test(mlp_test nn/mlp_test.cc)
evb_add_test(separation_test core/separation_test.cc)
evb_add_test(fit_test core/fit_test.cc)

evb_add_test(reward_tools_test tools/reward_tools_test.cc)
target_link_libraries(reward_tools_test PRIVATE evb::tools)

evb_add_test(wire_types_test lcmtypes/wire_types_test.cc)
target_link_libraries(wire_types_test PRIVATE evb::lcmtypes)

evb_add_test(request_handler_test server/request_handler_test.cc)
target_link_libraries(request_handler_test PRIVATE evb::server)
evb_add_test(reward_server_test server/reward_server_test.cc)
target_link_libraries(reward_server_test PRIVATE evb::server)
evb_add_test(row_independence_test core/row_independence_test.cc)
