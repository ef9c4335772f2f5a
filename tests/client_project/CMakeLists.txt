# A robot project of one's own that uses semmap's installed C++ client and nothing else of
# semmap: it finds neither PCL, nor OpenCV, nor OctoMap. tests/client_project.sh installs semmap
# into a temporary prefix, configures this project against it (CMAKE_PREFIX_PATH and
# PKG_CONFIG_PATH) and runs both programs against the installed semmapd.
cmake_minimum_required(VERSION 3.22)
project(semmap_client_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The CMake package: semmap::client brings its include directories and what it links.
find_package(semmap 0.1 CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE semmap::client)

# The same program through pkg-config, as a Makefile or another build system would use it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SEMMAP_CLIENT REQUIRED IMPORTED_TARGET semmap-client)
add_executable(consumer_pc consumer.cpp)
target_link_libraries(consumer_pc PRIVATE PkgConfig::SEMMAP_CLIENT)
