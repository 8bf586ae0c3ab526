# evb_io: .npy arrays and model files on disk.
add_library(evb_io
  npy.cc
  model_file.cc
)
add_library(evb::io ALIAS evb_io)
target_include_directories(evb_io PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(evb_io PUBLIC cxx_std_20)
target_link_libraries(evb_io PUBLIC evb::core)
evb_set_warnings(evb_io)
