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

# Goals in words: a phrase over a map of 1,000 objects, beside the nearest-object query.
add_executable(semmap_bench_language language_bench.cpp)
target_link_libraries(semmap_bench_language PRIVATE semmap_language semmap_options
                                                    benchmark::benchmark)
