# evb_kernels: row-stable float32 SIMD kernels (a row's result never depends on the rows beside
# it), used by the sieve estimator and the float32 networks.
evb_library(kernels SOURCES row_projection.cc triangular_row_norms.cc DEPS evb::base Eigen3::Eigen)
