cmake_minimum_required(VERSION 3.22)
project(evb VERSION 0.1.0 LANGUAGES CXX)

# build options, all prefixed
option(EVB_WERROR "Treat compiler warnings as errors" OFF)
option(EVB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(EVB_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(EVB_FUZZ "Build the fuzz harnesses as libFuzzer binaries (clang; scripts/fuzz.sh)" OFF)
option(EVB_NATIVE "Compile for this machine's CPU (-march=native): 4-5x faster Eigen kernels" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)

include(cmake/EvbWarnings.cmake)
include(cmake/EvbLcm.cmake)
include(cmake/EvbLibrary.cmake)

# one instruction set for every target: Eigen's alignment must agree across translation units
if(EVB_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native EVB_HAS_MARCH_NATIVE)
  if(EVB_HAS_MARCH_NATIVE)
    # AVX-512 is left out: GCC 12 warns falsely inside its intrinsics (-Wmaybe-uninitialized)
    add_compile_options(-march=native -mno-avx512f)
  endif()
endif()

add_subdirectory(lcmtypes)
add_subdirectory(io)
add_subdirectory(nn)
add_subdirectory(core)
add_subdirectory(protocol)
add_subdirectory(rl)
add_subdirectory(tools)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(sim)
add_subdirectory(experts)
add_subdirectory(workers)

if(EVB_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()

if(EVB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
