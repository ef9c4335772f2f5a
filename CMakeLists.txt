cmake_minimum_required(VERSION 3.22)
# C is enabled only because VTK (through PCL) asks for MPI's C interface.
project(semmap VERSION 0.1.0 LANGUAGES C CXX)

option(SEMMAP_BUILD_TESTS "Build the unit and integration tests" ON)
option(SEMMAP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SEMMAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SEMMAP_WERROR "Treat compiler warnings as errors" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_program(SEMMAP_CCACHE ccache)
if(SEMMAP_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SEMMAP_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SemmapOptions)
include(SemmapDependencies)

add_subdirectory(src)
add_subdirectory(tools)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(client)

if(SEMMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SEMMAP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
