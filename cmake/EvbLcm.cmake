# LCM 1.3.1 ships only lcm.pc (no CMake package, no lcm_wrap_types): this wraps pkg-config for
# the library and lcm-gen for the message types.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN lcm-gen REQUIRED)

# evb_lcm_types(target FILES a.lcm b.lcm ...): generates C++ headers into the build tree and
# defines an INTERFACE library `target` that carries their include directory and liblcm.
function(evb_lcm_types target)
  cmake_parse_arguments(ARG "" "" "FILES" ${ARGN})
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
  set(stamp ${out_dir}/${target}.stamp)
  set(sources)
  foreach(f ${ARG_FILES})
    list(APPEND sources ${CMAKE_CURRENT_SOURCE_DIR}/${f})
  endforeach()
  add_custom_command(
    OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir}
    COMMAND ${LCM_GEN} --cpp --cpp-std=c++11 --cpp-hpath=${out_dir} ${sources}
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${sources}
    COMMENT "lcm-gen --cpp ${ARG_FILES}"
    VERBATIM)
  add_custom_target(${target}_gen DEPENDS ${stamp})
  add_library(${target} INTERFACE)
  add_dependencies(${target} ${target}_gen)
  # SYSTEM: the generated code is not ours and trips -Wpedantic
  target_include_directories(${target} SYSTEM INTERFACE ${out_dir})
  target_link_libraries(${target} INTERFACE PkgConfig::LCM)
endfunction()
