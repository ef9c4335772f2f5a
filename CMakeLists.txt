cmake_minimum_required(VERSION 3.22)
# C is enabled only because VTK (through PCL) asks for MPI's C interface.
project(semmap VERSION 0.1.0 LANGUAGES C CXX)

option(SEMMAP_BUILD_TESTS "Build the unit and integration tests" ON)
option(SEMMAP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SEMMAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SEMMAP_WERROR "Treat compiler warnings as errors" OFF)
option(SEMMAP_BUILD_WEB "Build the web viewer (needs node and npm)" ON)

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
include(GNUInstallDirs)
include(SemmapOptions)
include(SemmapDependencies)
# The module order, one way (cmake/SemmapLayers.cmake, checked below once every target exists):
#   core -> geometry -> recording -> nav, segmentation -> mapping -> sim, dataset, language,
#   localization
#   -> eval -> proto
#   -> store -> app, client -> http -> service
# proto links geometry only, so that the client, which links proto only, needs no PCL, OpenCV or
# OctoMap. A test checks the includes against the same order (tests/check_layers.py).
include(SemmapLayers)

add_subdirectory(src)
add_subdirectory(tools)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(client)
if(SEMMAP_BUILD_WEB)
  add_subdirectory(web)
endif()

if(SEMMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SEMMAP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

semmap_check_layers()
# cmake --install: the server, the tools and the client's package (cmake/SemmapInstall.cmake).
include(SemmapInstall)
# cpack -G DEB: semmap-server, semmap-tools, libsemmap-client-dev (cmake/SemmapPackaging.cmake).
include(SemmapPackaging)
