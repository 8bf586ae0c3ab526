# CMake generated Testfile for 
# Source directory: /work/main/tests
# Build directory: /work/main/build-kde/tests
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
include("/work/main/build-kde/tests/serialize_test[1]_include.cmake")
include("/work/main/build-kde/tests/student_t_test[1]_include.cmake")
include("/work/main/build-kde/tests/metrics_test[1]_include.cmake")
include("/work/main/build-kde/tests/npy_test[1]_include.cmake")
include("/work/main/build-kde/tests/model_file_test[1]_include.cmake")
include("/work/main/build-kde/tests/sieve_test[1]_include.cmake")
include("/work/main/build-kde/tests/ij_forest_test[1]_include.cmake")
include("/work/main/build-kde/tests/ntk_test[1]_include.cmake")
include("/work/main/build-kde/tests/kde_test[1]_include.cmake")
include("/work/main/build-kde/tests/red_test[1]_include.cmake")
include("/work/main/build-kde/tests/mlp_test[1]_include.cmake")
include("/work/main/build-kde/tests/separation_test[1]_include.cmake")
include("/work/main/build-kde/tests/fit_test[1]_include.cmake")
