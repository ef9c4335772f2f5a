# semmapd in three layers, each a library that links only what is below it:
#   semmap_store  (store/): the SessionStore interface and its backends, SQLite and PostgreSQL
#   semmap_app    (app/):   sessions, the frame pipeline, queries, events, metrics; no httplib,
#                           no sqlite
#   semmap_http   (http/):  the routes, one file per resource, and the one error-to-status
#                           function; the only place that includes httplib
add_library(semmap_store
  store/open_store.cpp store/sqlite_store.cpp store/sqlite_schema.cpp store/pg_store.cpp
  store/pg_schema.cpp store/pg_map_rows.cpp store/pg_leases.cpp store/pg_util.cpp store/copy_store.cpp store/settings_rows.cpp)
target_include_directories(semmap_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_store
  PUBLIC semmap_mapping semmap_language
  PRIVATE semmap_proto semmap_options PkgConfig::SQLITE3 PkgConfig::LIBPQ
          nlohmann_json::nlohmann_json)

add_library(semmap_app
  app/event_log.cpp app/frame_decoder.cpp app/frame_pool.cpp app/frames.cpp
  app/relocalize.cpp app/frame_log.cpp
  app/cluster.cpp app/map_transfer.cpp app/metered_store.cpp app/metrics.cpp app/queries.cpp app/segment.cpp app/service.cpp
  app/session_settings.cpp app/wire.cpp)
target_include_directories(semmap_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_app
  PUBLIC semmap_store semmap_proto semmap_mapping semmap_sim semmap_localization Threads::Threads
         nlohmann_json::nlohmann_json
  PRIVATE semmap_options PNG::PNG)

add_library(semmap_http
  http/server.cpp http/status.cpp http/request.cpp http/routes_service.cpp
  http/routes_sessions.cpp http/routes_frames.cpp http/routes_map.cpp http/routes_queries.cpp
  http/routes_events.cpp http/routes_regions.cpp http/forward.cpp)
target_include_directories(semmap_http PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_http
  PUBLIC semmap_app PkgConfig::HTTPLIB
  PRIVATE semmap_options)

# What tests and benchmarks link: the whole service with its configuration.
add_library(semmap_service config.cpp)
target_link_libraries(semmap_service PUBLIC semmap_http PRIVATE semmap_options)

add_executable(semmapd main.cpp)
target_link_libraries(semmapd PRIVATE semmap_service semmap_options)
