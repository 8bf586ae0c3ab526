# evb_io: .npy arrays and model files on disk.
evb_library(io SOURCES npy.cc model_file.cc DEPS evb::core)
