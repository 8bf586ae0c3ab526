# evb_nn: small dense networks on Eigen (MLPs, Adam), shared by RED and the RL learners, and a
# row-stable float32 forward pass of an MLP (RED's float32 scoring).
evb_library(nn SOURCES adam.cc mlp.cc mlp_float32.cc DEPS evb::base evb::kernels Eigen3::Eigen)
