# evb_core: the support estimators and the reward math. No file or network I/O here.
add_library(evb_core
  check.cc
  estimator.cc
  fit.cc
  metrics.cc
  model.cc
  registry.cc
  reward_transform.cc
  separation.cc
  serialize.cc
  standardizer.cc
  student_t.cc
  estimators/ij_forest.cc
  estimators/kde.cc
  estimators/ntk.cc
  estimators/red.cc
  estimators/regression_tree.cc
  estimators/sieve.cc
  estimators/sieve_basis.cc
)
add_library(evb::core ALIAS evb_core)
target_include_directories(evb_core PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(evb_core PUBLIC cxx_std_20)
target_link_libraries(evb_core PUBLIC Eigen3::Eigen TBB::tbb evb::nn)
evb_set_warnings(evb_core)
