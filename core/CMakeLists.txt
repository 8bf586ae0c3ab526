# evb_base: checks, errors and byte serialisation, used by every library (nn included).
evb_library(base SOURCES check.cc serialize.cc DEPS Eigen3::Eigen)

# evb_core: the support estimators and the reward math. No file or network I/O here.
evb_library(core
  SOURCES
  estimator.cc
  fit.cc
  metrics.cc
  model.cc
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
  DEPS evb::base evb::nn Eigen3::Eigen TBB::tbb
)
# the loops around core/fast_math.h's FastExp (KDE's clamped exponents) and FastCos (the rff
# basis's quadrant choice) have selections; without trapping math (no FP exceptions are used
# anywhere) GCC turns them into vector max and blends and vectorises the loops
set_source_files_properties(estimators/kde.cc estimators/sieve_basis.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
