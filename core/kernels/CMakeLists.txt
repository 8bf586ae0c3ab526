# evb_kernels: row-stable float32 SIMD kernels (a row's result never depends on the rows beside
# it), used by the sieve estimator, the float32 networks and the KDE.
evb_library(kernels SOURCES gaussian_sums.cc row_projection.cc triangular_row_norms.cc DEPS evb::base Eigen3::Eigen)
