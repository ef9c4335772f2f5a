# The client library (typed calls for every route of the API) and the `semmap` CLI.
add_library(semmap_client client.cpp images.cpp)
target_include_directories(semmap_client PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(semmap_client
  PUBLIC semmap_proto nlohmann_json::nlohmann_json
  PRIVATE semmap_options PkgConfig::HTTPLIB PNG::PNG Threads::Threads)

add_executable(semmap cli/main.cpp cli/commands.cpp cli/replay.cpp cli/language.cpp)
target_link_libraries(semmap PRIVATE semmap_client semmap_recording semmap_options Threads::Threads)
