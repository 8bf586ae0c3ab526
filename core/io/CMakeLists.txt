# evb_io: files on disk: .npy arrays and atomic whole-file writes (used by model files, the RL
# logs and checkpoints, the tools).
evb_library(io SOURCES npy.cc DEPS evb::base)
