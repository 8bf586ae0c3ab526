# The estimator library: everything between expert rows and a support score, with no network.
#   base/        checks, errors, byte serialisation and framed files
#   io/          files on disk: .npy arrays, atomic writes
#   kernels/     row-stable float32 SIMD kernels (a row's result never depends on the rows beside it)
#   nn/          small dense networks on Eigen (RED, the RL learners), and their float32 forward pass
#   (this folder and estimators/)  evb_core: the estimator interface, every estimator, fitting,
#                tau calibration, the reward transform and model files (through io/); no network
add_subdirectory(base)
add_subdirectory(io)
add_subdirectory(kernels)
add_subdirectory(nn)

evb_library(core
  SOURCES
  estimator.cc
  fit.cc
  metrics.cc
  model.cc
  model_file.cc
  precision.cc
  registry.cc
  reward_transform.cc
  separation.cc
  standardizer.cc
  student_t.cc
  estimators/ij_forest.cc
  estimators/kde.cc
  estimators/ntk.cc
  estimators/red.cc
  estimators/regression_tree.cc
  estimators/sieve.cc
  estimators/sieve_basis.cc
  DEPS evb::base evb::io evb::kernels evb::nn Eigen3::Eigen TBB::tbb
)
# the loops around core/fast_math.h's FastExp (KDE's clamped exponents) and FastCos (the rff
# basis's quadrant choice) have selections; without trapping math (no FP exceptions are used
# anywhere) GCC turns them into vector max and blends and vectorises the loops
set_source_files_properties(estimators/kde.cc estimators/sieve_basis.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)

