# CMake generated Testfile for 
# Source directory: /work/main/tests
# Build directory: /work/main/build-ntk/tests
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
include("/work/main/build-ntk/tests/serialize_test[1]_include.cmake")
include("/work/main/build-ntk/tests/student_t_test[1]_include.cmake")
include("/work/main/build-ntk/tests/metrics_test[1]_include.cmake")
include("/work/main/build-ntk/tests/npy_test[1]_include.cmake")
include("/work/main/build-ntk/tests/model_file_test[1]_include.cmake")
include("/work/main/build-ntk/tests/sieve_test[1]_include.cmake")
include("/work/main/build-ntk/tests/ij_forest_test[1]_include.cmake")
include("/work/main/build-ntk/tests/ntk_test[1]_include.cmake")
include("/work/main/build-ntk/tests/kde_test[1]_include.cmake")
include("/work/main/build-ntk/tests/red_test[1]_include.cmake")
include("/work/main/build-ntk/tests/mlp_test[1]_include.cmake")
include("/work/main/build-ntk/tests/separation_test[1]_include.cmake")
include("/work/main/build-ntk/tests/fit_test[1]_include.cmake")
