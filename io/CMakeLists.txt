# evb_io: .npy arrays and model files on disk, and child processes.
evb_library(io SOURCES npy.cc model_file.cc child_process.cc DEPS evb::core)
