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
  list(TRANSFORM ARG_FILES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE sources)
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

# evb_lcm_java_types(target FILES a.lcm ...): the same types as Java classes in
# ${CMAKE_BINARY_DIR}/java/${target}.jar, for LCM's Java tools (lcm-spy decodes the traffic with
# them: scripts/lcm_spy.sh). Built only where a JDK (javac, jar) and Debian's liblcm-java
# (/usr/share/java/lcm.jar) are present; elsewhere it says so once and defines nothing.
function(evb_lcm_java_types target)
  cmake_parse_arguments(ARG "" "" "FILES" ${ARGN})
  find_package(Java COMPONENTS Development QUIET)
  find_file(EVB_LCM_JAR lcm.jar PATHS /usr/share/java NO_DEFAULT_PATH)
  if(NOT Java_JAVAC_EXECUTABLE OR NOT Java_JAR_EXECUTABLE OR NOT EVB_LCM_JAR)
    message(STATUS "EVB: no JDK or no /usr/share/java/lcm.jar (default-jdk-headless, liblcm-java): "
                   "the Java message types for lcm-spy are not built")
    return()
  endif()
  set(src_dir ${CMAKE_CURRENT_BINARY_DIR}/java_src)
  set(class_dir ${CMAKE_CURRENT_BINARY_DIR}/java_classes)
  set(jar ${CMAKE_BINARY_DIR}/java/${target}.jar)
  list(TRANSFORM ARG_FILES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE sources)
  # lcm-gen writes one .java per type under src_dir/evblcm; javac takes the folder's files
  add_custom_command(
    OUTPUT ${jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${src_dir} ${class_dir}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${src_dir} ${class_dir} ${CMAKE_BINARY_DIR}/java
    COMMAND ${LCM_GEN} --java --jpath=${src_dir} ${sources}
    COMMAND ${CMAKE_COMMAND} -DJAVAC=${Java_JAVAC_EXECUTABLE} -DLCM_JAR=${EVB_LCM_JAR} -DSRC=${src_dir}
            -DOUT=${class_dir} -P ${PROJECT_SOURCE_DIR}/cmake/EvbJavac.cmake
    COMMAND ${Java_JAR_EXECUTABLE} cf ${jar} -C ${class_dir} .
    DEPENDS ${sources} ${PROJECT_SOURCE_DIR}/cmake/EvbJavac.cmake
    COMMENT "lcm-gen --java ${ARG_FILES}, javac, jar: ${jar}"
    VERBATIM)
  add_custom_target(${target} ALL DEPENDS ${jar})
  set(EVB_LCM_TYPES_JAR ${jar} PARENT_SCOPE)
endfunction()
