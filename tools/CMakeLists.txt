add_executable(semmap-eval semmap-eval/main.cpp)
target_include_directories(semmap-eval PRIVATE common)
target_link_libraries(semmap-eval PRIVATE semmap_eval semmap_options)

add_executable(semmap-data semmap-data/main.cpp)
target_include_directories(semmap-data PRIVATE common)
target_link_libraries(semmap-data PRIVATE semmap_sim semmap_mapping semmap_options)
