cmake_minimum_required(VERSION 3.22)
project(evb VERSION 0.1.0 LANGUAGES CXX)

# build options, all prefixed
option(EVB_WERROR "Treat compiler warnings as errors" OFF)
option(EVB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(EVB_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(EVB_FUZZ "Build the fuzz harnesses as libFuzzer binaries (clang; scripts/fuzz.sh)" OFF)
set(EVB_SANITIZE "" CACHE STRING "Sanitizers for every target: address, undefined, address,undefined or thread (scripts/sanitize.sh)")
option(EVB_NATIVE "Compile for this machine's CPU (-march=native): 4-5x faster Eigen kernels" ON)
option(EVB_AVX512 "With EVB_NATIVE: use AVX-512 where the CPU has it (OFF: AVX2 at most)" ON)

# ccache when installed (scripts/install_deps.sh installs it; its cache lives outside the tree)
find_program(EVB_CCACHE ccache)
if(EVB_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${EVB_CCACHE})
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)
# the programs' command lines and JSON output (header-only)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

include(cmake/EvbWarnings.cmake)
include(cmake/EvbLcm.cmake)
include(cmake/EvbLibrary.cmake)

# one instruction set for every target: Eigen's alignment must agree across translation units
if(EVB_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native EVB_HAS_MARCH_NATIVE)
  if(EVB_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
    if(NOT EVB_AVX512)
      add_compile_options(-mno-avx512f)
    elseif(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 12.3)
      # GCC 12.2 (Debian 12) warns falsely inside its own AVX-512 intrinsics: the header says why
      add_compile_options("SHELL:-include ${CMAKE_SOURCE_DIR}/cmake/avx512_intrinsics_gcc12.h")
    endif()
  endif()
endif()

if(EVB_SANITIZE)
  # -g1: line tables and function names, enough for the sanitizers' reports; full -g made the
  # sanitizer trees' compile about 1.5x slower
  add_compile_options(-fsanitize=${EVB_SANITIZE} -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=${EVB_SANITIZE})
  if(EVB_SANITIZE MATCHES "thread")
    # oneTBB capped at one thread in every program of this build (tests/support/tsan_serial_tbb.cc)
    add_library(evb_tsan_serial_tbb OBJECT tests/support/tsan_serial_tbb.cc)
    target_link_libraries(evb_tsan_serial_tbb PRIVATE TBB::tbb)
    link_libraries(evb_tsan_serial_tbb)
  endif()
  if(EVB_SANITIZE MATCHES "undefined")
    # lcm-cpp 1.3.1 casts its subscription through void* to a type the object does not have; the
    # vptr check flags every handler call (and with ASan the call then crashes)
    add_compile_options(-fno-sanitize=vptr)
  endif()
endif()

# every program in build/bin/, so a program finds the others next to itself (SiblingProgram);
# the test binaries stay in build/tests/ (tests/CMakeLists.txt)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# from the bottom up (docs/architecture.md): the estimator library, the wire types and the
# message layer, the programs' shared plumbing, the server and its client, the learning side,
# the command-line tools
add_subdirectory(core)
add_subdirectory(lcmtypes)
add_subdirectory(protocol)
add_subdirectory(tools/cli)
add_subdirectory(client)
add_subdirectory(server)
add_subdirectory(learning)
add_subdirectory(tools)

# the Python package evb (python/): on by default where pybind11 is installed (pybind11-dev)
# (python/CMakeLists.txt finds the interpreter before pybind11, so only its header is looked for
# here); off in sanitizer and fuzzing trees: an instrumented extension cannot load into the plain
# interpreter
find_path(EVB_PYBIND11_INCLUDE pybind11/pybind11.h)
if(EVB_PYBIND11_INCLUDE AND NOT EVB_SANITIZE AND NOT EVB_FUZZ)
  option(EVB_BUILD_PYTHON "Build the Python module evb into build/python (pybind11)" ON)
else()
  option(EVB_BUILD_PYTHON "Build the Python module evb into build/python (pybind11)" OFF)
endif()
if(EVB_BUILD_PYTHON AND (EVB_SANITIZE OR EVB_FUZZ))
  message(STATUS "EVB_BUILD_PYTHON ignored: not built with EVB_SANITIZE or EVB_FUZZ")
  set(EVB_BUILD_PYTHON OFF)
endif()
if(EVB_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(EVB_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()

if(EVB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
