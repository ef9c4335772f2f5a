# A robot project of one's own that uses semmap's C++ client and nothing else of semmap: it finds
# neither PCL, nor OpenCV, nor OctoMap. tests/client_project.sh configures it against a semmap
# build tree and runs it against a real semmapd.
cmake_minimum_required(VERSION 3.22)
project(semmap_client_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(SEMMAP_SOURCE_DIR "" CACHE PATH "semmap's source tree (for the headers)")
set(SEMMAP_LIBRARY_DIR "" CACHE PATH "the lib/ folder of a semmap build")
set(SEMMAP_EXTRA_FLAGS "" CACHE STRING "compile and link flags the build used (sanitizers)")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)

add_executable(consumer consumer.cpp)
target_include_directories(consumer PRIVATE
  ${SEMMAP_SOURCE_DIR}/client/include ${SEMMAP_SOURCE_DIR}/proto/include
  ${SEMMAP_SOURCE_DIR}/include)
separate_arguments(extra UNIX_COMMAND "${SEMMAP_EXTRA_FLAGS}")
target_compile_options(consumer PRIVATE ${extra})
target_link_options(consumer PRIVATE ${extra})
# The client and what it stands on, lowest last.
target_link_libraries(consumer PRIVATE
  ${SEMMAP_LIBRARY_DIR}/libsemmap_client.a ${SEMMAP_LIBRARY_DIR}/libsemmap_proto.a
  ${SEMMAP_LIBRARY_DIR}/libsemmap_geometry.a ${SEMMAP_LIBRARY_DIR}/libsemmap_core.a
  PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Eigen3::Eigen Threads::Threads)
