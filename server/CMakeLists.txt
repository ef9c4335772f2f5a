add_library(semmap_server_http segment_api.cpp http_server.cpp)
target_include_directories(semmap_server_http PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_server_http
  PUBLIC semmap_sim PkgConfig::HTTPLIB Threads::Threads
  PRIVATE semmap_options nlohmann_json::nlohmann_json)

add_executable(semmap-server main.cpp)
target_link_libraries(semmap-server PRIVATE semmap_server_http semmap_options nlohmann_json::nlohmann_json)
