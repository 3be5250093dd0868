cmake_minimum_required(VERSION 3.25)
project(hoverlab VERSION 0.1.0 LANGUAGES C CXX)

# Host code is C++20; firmware/ sets its own freestanding C++17 flags.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# __FILE__ relative to the source tree: HOVERLAB_CHECK's messages name
# "model/dynamics.cpp:173", not the build machine's checkout path. ccache with
# a base_dir passes the compiler "../model/dynamics.cpp" instead, which this
# map leaves as it is (still no checkout path).
add_compile_options(-fmacro-prefix-map=${CMAKE_SOURCE_DIR}/=)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(HOVERLAB_BUILD_TESTS "Build the unit and end-to-end tests" ON)
option(HOVERLAB_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(HOVERLAB_BUILD_FIRMWARE_TARGETS "Cross-build the Cortex-M images (needs arm-none-eabi-gcc)" ON)
option(HOVERLAB_BUILD_FUZZERS "Build the libFuzzer targets (needs clang++) and run them bounded in the tests" ON)
option(HOVERLAB_WITH_MPI "Spread validate's Monte Carlo over the ranks of mpirun (needs an MPI, e.g. libopenmpi-dev)" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(CLI11 CONFIG REQUIRED)
find_package(LAPACK REQUIRED)
find_package(OpenSSL REQUIRED)   # SHA-256 of input files (provenance)
# MPI (optional): `mpirun -np R hoverlab validate ...` spreads the Monte Carlo
# over the ranks (cli/mpi_world.h). Without it everything else builds and a
# run under mpirun says that it cannot spread.
set(HOVERLAB_MPI_FOUND OFF)
if(HOVERLAB_WITH_MPI)
  find_package(MPI COMPONENTS C)
  if(MPI_C_FOUND)
    set(HOVERLAB_MPI_FOUND ON)
    find_program(HOVERLAB_MPIEXEC NAMES mpirun mpiexec HINTS ${MPIEXEC_EXECUTABLE})
    message(STATUS "MPI found (${MPI_C_VERSION}): hoverlab validate runs under mpirun spread the Monte Carlo")
  else()
    message(STATUS "MPI not found: hoverlab validate cannot spread over mpirun ranks (use --shard and merge; "
                   "install libopenmpi-dev for it)")
  endif()
endif()
# Ipopt: the structured-gain tuner (design/tune_*.cpp) includes it unconditionally.
pkg_check_modules(IPOPT IMPORTED_TARGET ipopt)
if(NOT IPOPT_FOUND)
  message(FATAL_ERROR "Ipopt not found by pkg-config: `hoverlab tune` needs it. "
                      "On Debian: apt-get install coinor-libipopt-dev (scripts/install-deps does it)")
endif()

# Host warning set, applied per target through this interface library.
add_library(hoverlab_warnings INTERFACE)
target_compile_options(hoverlab_warnings INTERFACE -Wall -Wextra -Wpedantic)

include(cmake/sources.cmake)

configure_file(${CMAKE_SOURCE_DIR}/cmake/version.h.in ${CMAKE_BINARY_DIR}/generated/hoverlab_version.h @ONLY)

# Dependencies point one way, down this list (docs/architecture.md).
add_subdirectory(common)
add_subdirectory(model)
add_subdirectory(identify)
add_subdirectory(linearize)
add_subdirectory(design)
add_subdirectory(codegen)
add_subdirectory(firmware)
add_subdirectory(validate)
add_subdirectory(cli)

if(HOVERLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HOVERLAB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
