# ROAR: the repository of objects and attributes with roles.
cmake_minimum_required(VERSION 3.25)
project(roar VERSION 0.1.0 LANGUAGES C CXX)

option(ROAR_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(ROAR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ROAR_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(ROAR_FUZZ "Build only the libFuzzer targets (tests/fuzz; needs Clang)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

# Language standard and warnings live in one INTERFACE target that every
# project target links PRIVATE.
add_library(roar_options INTERFACE)
add_library(roar::options ALIAS roar_options)
target_compile_features(roar_options INTERFACE cxx_std_20)
target_compile_options(roar_options INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${ROAR_WERROR}>:-Werror>
                       # GCC 12 at -O3 (Release) reports impossible overlaps in inlined
                       # std::string concatenation (GCC bug 105651): not errors.
                       $<$<AND:$<CXX_COMPILER_ID:GNU>,$<BOOL:${ROAR_WERROR}>>:-Wno-error=restrict>)
set(CMAKE_CXX_EXTENSIONS OFF)

include(RoarDependencies)
include(RoarHelpers)

add_subdirectory(common)
add_subdirectory(proto)
if(ROAR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ROAR_FUZZ needs Clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  enable_testing()
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(learners)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(planner)
add_subdirectory(robot)

if(ROAR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ROAR_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# What every target links, for the module-wall check (scripts/check-layers).
include(RoarLayers)
roar_write_link_graph("${PROJECT_BINARY_DIR}/layers/links.txt")
