# CMake generated Testfile for 
# Source directory: /work/main/tests
# Build directory: /work/main/build-ij/tests
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
include("/work/main/build-ij/tests/serialize_test[1]_include.cmake")
include("/work/main/build-ij/tests/student_t_test[1]_include.cmake")
include("/work/main/build-ij/tests/metrics_test[1]_include.cmake")
include("/work/main/build-ij/tests/npy_test[1]_include.cmake")
include("/work/main/build-ij/tests/model_file_test[1]_include.cmake")
include("/work/main/build-ij/tests/sieve_test[1]_include.cmake")
include("/work/main/build-ij/tests/ij_forest_test[1]_include.cmake")
include("/work/main/build-ij/tests/ntk_test[1]_include.cmake")
include("/work/main/build-ij/tests/kde_test[1]_include.cmake")
include("/work/main/build-ij/tests/red_test[1]_include.cmake")
include("/work/main/build-ij/tests/mlp_test[1]_include.cmake")
include("/work/main/build-ij/tests/separation_test[1]_include.cmake")
include("/work/main/build-ij/tests/fit_test[1]_include.cmake")
