# One library per module; each links only the modules before it:
# core -> geometry -> recording -> nav, segmentation -> mapping -> localization, sim, dataset,
# language -> eval.

add_library(semmap_core core/result.cpp core/types.cpp core/class_registry.cpp core/image_size.cpp
  core/names.cpp)
target_include_directories(semmap_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(semmap_core PUBLIC Eigen3::Eigen PRIVATE semmap_options)

add_library(semmap_geometry
  geometry/camera.cpp geometry/transform.cpp geometry/frame_tree.cpp geometry/pose_noise.cpp)
target_link_libraries(semmap_geometry PUBLIC semmap_core PRIVATE semmap_options)

# Recorded sequences read as the API's frame parts: files, libpng, libjpeg and rosbag_storage
# only, so that the CLI that replays them links no PCL, OpenCV or OctoMap.
add_library(semmap_recording recording/recording.cpp recording/tum_layout.cpp
  recording/ground_truth.cpp recording/image_io.cpp recording/tum_layout_recording.cpp
  recording/tum_benchmark_recording.cpp recording/scannet_recording.cpp recording/scannet_labels.cpp
  recording/rosbag_recording.cpp)
target_link_libraries(semmap_recording
  PUBLIC semmap_geometry
  PRIVATE semmap_options nlohmann_json::nlohmann_json PNG::PNG JPEG::JPEG semmap_rosbag)

add_library(semmap_nav nav/occupancy_grid.cpp nav/planner.cpp nav/path_search.cpp)
target_link_libraries(semmap_nav
  PUBLIC semmap_geometry
  PRIVATE semmap_options opencv_core opencv_imgcodecs yaml-cpp)

add_library(semmap_segmentation
  segmentation/frame.cpp
  segmentation/decode.cpp
  segmentation/pcd_reader.cpp
  segmentation/pcd_header.cpp
  segmentation/segmenter.cpp
  segmentation/erosion.cpp
  segmentation/expansion.cpp
  segmentation/expansion_reference.cpp
  segmentation/support_plane.cpp
  segmentation/onnx_segmenter.cpp)
target_include_directories(semmap_segmentation PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_segmentation
  PUBLIC semmap_geometry
  PRIVATE semmap_options opencv_core opencv_imgproc opencv_imgcodecs opencv_dnn semmap_pcl
          semmap_octomap nlohmann_json::nlohmann_json)

add_library(semmap_mapping
  mapping/semantic_map.cpp
  mapping/semantic_map_cells.cpp
  mapping/objects.cpp
  mapping/map_io.cpp
  mapping/session.cpp
  mapping/navigation.cpp
  mapping/block_codec.cpp)
target_link_libraries(semmap_mapping
  PUBLIC semmap_segmentation semmap_nav
  PRIVATE semmap_options semmap_octomap nlohmann_json::nlohmann_json)

add_library(semmap_sim sim/scene.cpp sim/sequence_writer.cpp)
target_link_libraries(semmap_sim
  PUBLIC semmap_segmentation semmap_nav
  PRIVATE semmap_options opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)

add_library(semmap_dataset dataset/tum_sequence.cpp dataset/frame_message.cpp dataset/replay.cpp)
target_link_libraries(semmap_dataset
  PUBLIC semmap_recording semmap_segmentation semmap_mapping
  PRIVATE semmap_options)

add_library(semmap_eval eval/exp1.cpp eval/map_eval.cpp eval/localize_eval.cpp
  eval/scannet_truth.cpp)
# PCL's PLY reader reads ScanNet's meshes (eval/scannet_truth.cpp).
target_link_libraries(semmap_eval
  PUBLIC semmap_dataset semmap_mapping semmap_localization
  PRIVATE semmap_options semmap_pcl nlohmann_json::nlohmann_json)

# Goals in words: regions, the phrase grammar and its answers over a session's objects.
add_library(semmap_language
  language/region.cpp
  language/lexicon.cpp
  language/phrase.cpp
  language/parser.cpp
  language/relations.cpp
  language/answer.cpp
  language/region_goal.cpp)
target_link_libraries(semmap_language PUBLIC semmap_mapping PRIVATE semmap_options)

# Semantic relocalization: where a frame was taken, from the objects it sees (above mapping).
add_library(semmap_localization
  localization/hypotheses.cpp
  localization/refine.cpp
  localization/localize.cpp)
target_link_libraries(semmap_localization
  PUBLIC semmap_mapping
  PRIVATE semmap_options semmap_pcl)
