# CMake generated Testfile for 
# Source directory: /work/main/tests
# Build directory: /work/main/build-red/tests
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
include("/work/main/build-red/tests/serialize_test[1]_include.cmake")
include("/work/main/build-red/tests/student_t_test[1]_include.cmake")
include("/work/main/build-red/tests/metrics_test[1]_include.cmake")
include("/work/main/build-red/tests/npy_test[1]_include.cmake")
include("/work/main/build-red/tests/model_file_test[1]_include.cmake")
include("/work/main/build-red/tests/sieve_test[1]_include.cmake")
include("/work/main/build-red/tests/ij_forest_test[1]_include.cmake")
include("/work/main/build-red/tests/ntk_test[1]_include.cmake")
include("/work/main/build-red/tests/kde_test[1]_include.cmake")
include("/work/main/build-red/tests/red_test[1]_include.cmake")
include("/work/main/build-red/tests/mlp_test[1]_include.cmake")
include("/work/main/build-red/tests/separation_test[1]_include.cmake")
include("/work/main/build-red/tests/fit_test[1]_include.cmake")
