# Benchmarks (issue 6): Google Benchmark programs, each also a ctest smoke test on tiny inputs.
find_package(benchmark REQUIRED)

add_executable(kernels_bench kernels_bench.cc)
target_link_libraries(kernels_bench PRIVATE evb::core evb::io benchmark::benchmark TBB::tbb)
target_compile_definitions(kernels_bench PRIVATE EVB_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                 EVB_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
evb_set_warnings(kernels_bench)

# cos and exp: the project's FastCos / FastExp against SLEEF (Debian libsleef-dev) and the C library
find_path(SLEEF_INCLUDE_DIR sleef.h REQUIRED)
find_library(SLEEF_LIBRARY sleef REQUIRED)
add_executable(vector_math_bench vector_math_bench.cc)
target_include_directories(vector_math_bench PRIVATE ${SLEEF_INCLUDE_DIR})
target_link_libraries(vector_math_bench PRIVATE evb::core benchmark::benchmark ${SLEEF_LIBRARY})
# as the kernels that use FastCos / FastExp are compiled (core/CMakeLists.txt), so GCC vectorises them alike
set_source_files_properties(vector_math_bench.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
evb_set_warnings(vector_math_bench)

# rollout throughput with rewards from reward_server against rewards scored in process
add_executable(rollout_bench rollout_bench.cc)
target_link_libraries(rollout_bench PRIVATE evb::experts evb::client)
evb_set_warnings(rollout_bench)

if(EVB_BUILD_TESTS)
  add_test(NAME kernels_bench_smoke COMMAND kernels_bench --smoke --benchmark_min_time=0.001)
  set_tests_properties(kernels_bench_smoke PROPERTIES LABELS bench TIMEOUT 300)
  # every variant within the accuracy its kernel needs (the program exits 1 otherwise)
  add_test(NAME vector_math_bench_smoke COMMAND vector_math_bench --benchmark_min_time=0.001)
  set_tests_properties(vector_math_bench_smoke PROPERTIES LABELS bench TIMEOUT 120)
endif()

# the peers (NumPy / scikit-learn) on tiny inputs: each checks its answer against a direct formula
if(EVB_BUILD_TESTS)
  add_test(NAME peers_smoke COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/peers/peers.py all --rows 500
                                    --batches 1,8 --repeats 1 --data ${PROJECT_SOURCE_DIR}/data)
  set_tests_properties(peers_smoke PROPERTIES LABELS bench TIMEOUT 300)
endif()

# bench/run.sh --smoke: kernels, peers, the server end to end (bench/e2e.py, real UDP multicast)
# and the report, on tiny inputs
if(EVB_BUILD_TESTS)
  add_test(NAME bench_report_smoke COMMAND bash ${PROJECT_SOURCE_DIR}/bench/run.sh --smoke --build ${PROJECT_BINARY_DIR}
                                           --out ${PROJECT_BINARY_DIR}/bench_smoke)
  set_tests_properties(bench_report_smoke PROPERTIES LABELS bench TIMEOUT 600
                       ENVIRONMENT "RESULTS_MD=${PROJECT_BINARY_DIR}/bench_smoke/RESULTS.md;FIGURES=${PROJECT_BINARY_DIR}/bench_smoke/figures"
                       PASS_REGULAR_EXPRESSION "bench/report: [0-9]+ kernel results, [0-9]+ peer results, [1-9][0-9]* end-to-end records")
endif()

# bench/fresh_server.py on a tiny budget: one Python caller on a fresh server (needs the module)
if(EVB_BUILD_TESTS AND EVB_BUILD_PYTHON)
  add_test(NAME fresh_server_smoke COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/fresh_server.py
                                           --build ${PROJECT_BINARY_DIR} --rows 64 --seconds 0.3)
  set_tests_properties(fresh_server_smoke PROPERTIES LABELS bench TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "fresh_server: 64 rows, [1-9][0-9]* calls: median call")
endif()
