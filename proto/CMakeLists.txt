# The API's wire forms (proto/openapi.yaml describes them): one struct per resource and answer,
# each with one toJson and one fromJson, shared by the server and the client. A leaf above
# geometry: it links core, geometry and nlohmann only, so that the client needs no PCL, OpenCV
# or OctoMap.
add_library(semmap_proto
  src/json.cpp src/error.cpp src/session.cpp src/frame.cpp src/query.cpp src/event.cpp
  src/segment.cpp src/language.cpp src/localize.cpp)
target_include_directories(semmap_proto PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(semmap_proto
  PUBLIC semmap_geometry nlohmann_json::nlohmann_json
  PRIVATE semmap_options)
