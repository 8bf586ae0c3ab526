# evb_nn: small dense networks on Eigen (MLPs, Adam), shared by RED and the RL learners.
evb_library(nn SOURCES adam.cc mlp.cc DEPS evb::base Eigen3::Eigen)
