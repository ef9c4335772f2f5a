# The API's JSON forms, shared by the server and the client so that both read and write the
# same documents (proto/openapi.yaml describes them).
add_library(semmap_proto wire.cpp)
target_include_directories(semmap_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(semmap_proto
  PUBLIC semmap_mapping nlohmann_json::nlohmann_json
  PRIVATE semmap_options)
