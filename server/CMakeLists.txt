add_executable(semmap-server main.cpp segment_api.cpp)
target_include_directories(semmap-server PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap-server PRIVATE semmap_sim semmap_options PkgConfig::HTTPLIB
                                            nlohmann_json::nlohmann_json Threads::Threads)
