# Every third-party dependency is found here, once; scripts/install-deps.sh installs them all.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs dnn)
find_package(octomap REQUIRED)
# VTK 9 (pulled in by PCL's io component) names MPI::MPI_C in its targets without finding MPI.
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.10 REQUIRED COMPONENTS common io kdtree search sample_consensus segmentation
                               registration features)
find_package(nlohmann_json 3 REQUIRED)
# ROS map_server grids come with a YAML file.
find_package(yaml-cpp REQUIRED)
# Debian's cpp-httplib is a compiled library found through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# Sessions, maps and the frame log are kept in SQLite.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
find_package(Threads REQUIRED)
# libpng: the recording readers' codecs (with libjpeg; the CLI's replay links these, not
# OpenCV) and the client's PNG frames from a robot's arrays (client/images.cpp).
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)

# OctoMap 1.9 exports variables, not targets; wrap them so that targets link it like the rest.
if(NOT TARGET semmap_octomap)
  add_library(semmap_octomap INTERFACE)
  target_include_directories(semmap_octomap SYSTEM INTERFACE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(semmap_octomap INTERFACE ${OCTOMAP_LIBRARIES})
endif()

# PCL's config sets include directories and definitions globally; keep them on one target.
if(NOT TARGET semmap_pcl)
  add_library(semmap_pcl INTERFACE)
  target_include_directories(semmap_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
  target_link_libraries(semmap_pcl INTERFACE ${PCL_LIBRARIES})
  target_compile_definitions(semmap_pcl INTERFACE ${PCL_DEFINITIONS})
endif()

if(SEMMAP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  # The 2D segmentation tests build their ONNX models with Debian's python3-onnx: Debian's own
  # interpreter, never another python3 that PATH may list first.
  find_program(SEMMAP_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
endif()
if(SEMMAP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# ROS 1 bags: Debian's rosbag_storage, sensor_msgs, tf2 (scripts/install-deps.sh). Debian's
# rosbag_storage.pc requires a pluginlib.pc that no Debian package ships (its pluginlib is ROS
# 2's, found by ament), so the library is found by name and the headers that rosbag/bag.h pulls
# in (pluginlib, class_loader, rcpputils, rcutils, ament_index_cpp) by their folders.
pkg_check_modules(SEMMAP_ROS REQUIRED IMPORTED_TARGET
  roslz4 rostime roscpp_serialization cpp_common tf2 sensor_msgs tf2_msgs geometry_msgs)
find_library(SEMMAP_ROSBAG_STORAGE rosbag_storage REQUIRED)
find_library(SEMMAP_CONSOLE_BRIDGE console_bridge REQUIRED)
find_package(Boost REQUIRED COMPONENTS filesystem)
find_path(SEMMAP_PLUGINLIB_INCLUDE pluginlib/class_loader.hpp PATH_SUFFIXES pluginlib REQUIRED)
find_path(SEMMAP_CLASS_LOADER_INCLUDE class_loader/multi_library_class_loader.hpp
  PATH_SUFFIXES class_loader REQUIRED)
find_path(SEMMAP_RCPPUTILS_INCLUDE rcpputils/shared_library.hpp PATH_SUFFIXES rcpputils REQUIRED)
find_path(SEMMAP_RCUTILS_INCLUDE rcutils/types.h PATH_SUFFIXES rcutils REQUIRED)
find_path(SEMMAP_AMENT_INDEX_INCLUDE ament_index_cpp/get_package_prefix.hpp
  PATH_SUFFIXES ament_index_cpp REQUIRED)
if(NOT TARGET semmap_rosbag)
  add_library(semmap_rosbag INTERFACE)
  target_include_directories(semmap_rosbag SYSTEM INTERFACE
    ${SEMMAP_PLUGINLIB_INCLUDE} ${SEMMAP_CLASS_LOADER_INCLUDE} ${SEMMAP_RCPPUTILS_INCLUDE}
    ${SEMMAP_RCUTILS_INCLUDE} ${SEMMAP_AMENT_INDEX_INCLUDE})
  target_link_libraries(semmap_rosbag INTERFACE
    ${SEMMAP_ROSBAG_STORAGE} PkgConfig::SEMMAP_ROS ${SEMMAP_CONSOLE_BRIDGE} Boost::filesystem)
endif()
