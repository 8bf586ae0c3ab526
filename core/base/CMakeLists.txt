# evb_base: checks, errors and byte serialisation, used by every library (nn included).
evb_library(base SOURCES check.cc random.cc serialize.cc DEPS Eigen3::Eigen)
