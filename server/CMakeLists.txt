# The service: routes, sessions, store. A library, so that tests and benchmarks link it.
add_library(semmap_service
  segment_api.cpp store.cpp metrics.cpp frame_request.cpp service.cpp http_server.cpp
  config.cpp)
target_include_directories(semmap_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_service
  PUBLIC semmap_proto semmap_mapping semmap_sim PkgConfig::HTTPLIB Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE semmap_options PkgConfig::SQLITE3)

add_executable(semmapd main.cpp)
target_link_libraries(semmapd PRIVATE semmap_service semmap_options)
