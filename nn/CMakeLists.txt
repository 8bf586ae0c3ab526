# evb_nn: small dense networks on Eigen (MLPs, Adam), shared by RED and the RL learners.
add_library(evb_nn
  adam.cc
  mlp.cc
)
add_library(evb::nn ALIAS evb_nn)
target_include_directories(evb_nn PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(evb_nn PUBLIC cxx_std_20)
target_link_libraries(evb_nn PUBLIC Eigen3::Eigen)
evb_set_warnings(evb_nn)
