add_executable(semmap_bench_segmentation segmentation_bench.cpp)
target_link_libraries(semmap_bench_segmentation PRIVATE semmap_sim semmap_dataset semmap_options
                                                        benchmark::benchmark)
