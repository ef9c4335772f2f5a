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

# One localize() call (median and p99), beside the 3D segmentation it starts with.
add_executable(semmap_bench_localize localize_bench.cpp)
target_link_libraries(semmap_bench_localize PRIVATE semmap_localization semmap_sim semmap_options
                                                    benchmark::benchmark)
