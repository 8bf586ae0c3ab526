# CMake generated Testfile for 
# Source directory: /work/main/tests
# Build directory: /work/main/build/tests
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
include("/work/main/build/tests/serialize_test[1]_include.cmake")
include("/work/main/build/tests/student_t_test[1]_include.cmake")
include("/work/main/build/tests/metrics_test[1]_include.cmake")
include("/work/main/build/tests/npy_test[1]_include.cmake")
include("/work/main/build/tests/model_file_test[1]_include.cmake")
include("/work/main/build/tests/sieve_test[1]_include.cmake")
include("/work/main/build/tests/ij_forest_test[1]_include.cmake")
include("/work/main/build/tests/ntk_test[1]_include.cmake")
include("/work/main/build/tests/kde_test[1]_include.cmake")
include("/work/main/build/tests/red_test[1]_include.cmake")
include("/work/main/build/tests/mlp_test[1]_include.cmake")
include("/work/main/build/tests/separation_test[1]_include.cmake")
include("/work/main/build/tests/fit_test[1]_include.cmake")
