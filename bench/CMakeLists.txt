add_executable(semmap_bench_segmentation segmentation_bench.cpp)
target_link_libraries(semmap_bench_segmentation PRIVATE semmap_sim semmap_dataset semmap_options
                                                        benchmark::benchmark)

add_executable(semmap_bench_fusion fusion_bench.cpp)
target_link_libraries(semmap_bench_fusion PRIVATE semmap_mapping semmap_sim semmap_dataset
                                                  semmap_octomap semmap_options benchmark::benchmark)

# The service over HTTP: frames/s end to end and nearest-query latency under ingest.
add_executable(semmap_bench_server server_bench.cpp)
target_link_libraries(semmap_bench_server PRIVATE semmap_service semmap_dataset semmap_sim
                                                  semmap_options nlohmann_json::nlohmann_json)

# Replicas on one PostgreSQL: take-over times, forwarding, ingest with 1 to 3 replicas.
add_executable(semmap_bench_cluster cluster_bench.cpp)
target_link_libraries(semmap_bench_cluster PRIVATE semmap_dataset semmap_sim semmap_options
                                                   PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
add_dependencies(semmap_bench_cluster semmapd)

# Goals in words: a phrase over a map of 1,000 objects, beside the nearest-object query.
add_executable(semmap_bench_language language_bench.cpp)
target_link_libraries(semmap_bench_language PRIVATE semmap_language semmap_options
                                                    benchmark::benchmark)

# Path queries on a 4096 x 4096 grid: the full distance field against the goal-directed search.
add_executable(semmap_bench_navigation navigation_bench.cpp)
target_link_libraries(semmap_bench_navigation PRIVATE semmap_mapping semmap_options
                                                      benchmark::benchmark)

# Imports of crafted OctoMap files (time here, peak memory under /usr/bin/time -v).
add_executable(semmap_bench_import import_bench.cpp)
target_include_directories(semmap_bench_import PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(semmap_bench_import PRIVATE semmap_mapping semmap_options
                                                  benchmark::benchmark)

# One localize() call (median and p99), beside the 3D segmentation it starts with.
add_executable(semmap_bench_localize localize_bench.cpp)
target_link_libraries(semmap_bench_localize PRIVATE semmap_localization semmap_sim semmap_options
                                                    benchmark::benchmark)
