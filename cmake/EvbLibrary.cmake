# evb_library(name SOURCES a.cc ... DEPS target ...): a static library evb_<name> with the alias
# evb::<name>, project-rooted includes, C++20, the project's warnings, and public dependencies.
function(evb_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(evb_${name} ${ARG_SOURCES})
  add_library(evb::${name} ALIAS evb_${name})
  target_include_directories(evb_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_features(evb_${name} PUBLIC cxx_std_20)
  target_link_libraries(evb_${name} PUBLIC ${ARG_DEPS})
  evb_set_warnings(evb_${name})
endfunction()
