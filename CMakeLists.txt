cmake_minimum_required(VERSION 3.25)
# C is enabled only for find_package(MPI C), which Debian's VTK config needs
project(binpick VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(BINPICK_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
set(BINPICK_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. 'address;undefined'")
option(BINPICK_BUILD_TESTS "Build the unit tests" ON)
option(BINPICK_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(BINPICK_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; scripts/fuzz.sh)" OFF)

find_program(BINPICK_CCACHE ccache)
if(BINPICK_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${BINPICK_CCACHE}")
endif()

include(cmake/BinpickWarnings.cmake)
if(BINPICK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BINPICK_FUZZ needs clang (CXX=clang++): libFuzzer is clang's")
  endif()
  # coverage for the fuzzers in every library they reach
  add_compile_options(-fsanitize=fuzzer-no-link -fno-sanitize-recover=all)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
# Debian's VTK 9.1 config (loaded by PCL's) links VTK::mpi against MPI::MPI_C: define it first
find_package(MPI COMPONENTS C)
# PCL (and through it VTK's full target set) found once here, so that every folder below sees
# the same imported targets: finding PCL in a folder after a narrower find_package(VTK) fails
find_package(PCL 1.13 REQUIRED COMPONENTS common io search kdtree filters features segmentation registration recognition)
find_package(TBB REQUIRED)

add_subdirectory(core)
add_subdirectory(storage)
add_subdirectory(render)
add_subdirectory(app)

if(BINPICK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BINPICK_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(BINPICK_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
