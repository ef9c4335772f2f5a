include(GoogleTest)

# Recorded data for integration tests: SEMMAP_DATA_DIR, else ../shared/data beside the project.
set(SEMMAP_TEST_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Recorded test data")

# PostgreSQL for the tests marked PG: one private server (tests/pg/pg_test_server.sh) started
# before them and stopped after them, in a folder of the build tree.
set(SEMMAP_PG_TEST_DIR "${CMAKE_BINARY_DIR}/pg-test-server")
add_test(NAME postgresql.start
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pg/pg_test_server.sh start ${SEMMAP_PG_TEST_DIR})
add_test(NAME postgresql.stop
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pg/pg_test_server.sh stop ${SEMMAP_PG_TEST_DIR})
set_tests_properties(postgresql.start PROPERTIES FIXTURES_SETUP postgresql LABELS unit)
set_tests_properties(postgresql.stop PROPERTIES FIXTURES_CLEANUP postgresql LABELS unit)

function(semmap_add_test name)
  # SERIAL: its tests run alone, for bounds on answer times that another test's load would blur.
  cmake_parse_arguments(ARG "PG;SERIAL" "LABEL" "SOURCES;LIBS" ${ARGN})
  set(serial "")
  if(ARG_SERIAL)
    set(serial RUN_SERIAL TRUE)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} semmap_options GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SEMMAP_TEST_DATA_DIR="${SEMMAP_TEST_DATA_DIR}")
  if(ARG_PG)
    target_link_libraries(${name} PRIVATE PkgConfig::LIBPQ)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/pg)
    target_compile_definitions(${name} PRIVATE
      SEMMAP_PG_TEST_SERVER="${CMAKE_CURRENT_SOURCE_DIR}/pg/pg_test_server.sh")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${ARG_LABEL} ${serial}
      FIXTURES_REQUIRED postgresql ENVIRONMENT SEMMAP_PG_TEST_DIR=${SEMMAP_PG_TEST_DIR})
  else()
    gtest_discover_tests(${name} PROPERTIES LABELS ${ARG_LABEL} ${serial} DISCOVERY_TIMEOUT 60)
  endif()
  if(SEMMAP_SANITIZE)
    # The sanitized build's tests are unoptimized: their own code is mostly calls into the
    # libraries (which stay at -O1), and it builds in half the time. A source file's options
    # come after the target's, so this -O0 wins.
    set_source_files_properties(${ARG_SOURCES} PROPERTIES COMPILE_OPTIONS -O0)
  endif()
endfunction()

semmap_add_test(semmap_unit_tests LABEL unit
  SOURCES
    unit/core/types_test.cpp
    unit/core/class_registry_test.cpp
    unit/segmentation/decode_test.cpp
    unit/segmentation/segmenter_test.cpp
    unit/segmentation/expansion_test.cpp
    unit/segmentation/support_plane_test.cpp
    unit/sim/scene_test.cpp
    unit/dataset/tum_sequence_test.cpp
    unit/eval/exp1_test.cpp
  LIBS semmap_eval semmap_sim)
target_link_libraries(semmap_unit_tests PRIVATE opencv_core opencv_imgcodecs semmap_octomap)

# The client's PNG writer for frames from arrays, read back by OpenCV.
semmap_add_test(semmap_client_image_tests LABEL unit
  SOURCES unit/client/images_test.cpp
  LIBS semmap_client)
target_link_libraries(semmap_client_image_tests PRIVATE opencv_core opencv_imgcodecs)

# The 2D segmentation: ONNX models written during the test run by tests/models/.
semmap_add_test(semmap_image_segmentation_tests LABEL unit
  SOURCES unit/segmentation/image_segmenter_test.cpp
  LIBS semmap_segmentation)
target_compile_definitions(semmap_image_segmentation_tests PRIVATE
  SEMMAP_PYTHON3="${SEMMAP_PYTHON3}"
  SEMMAP_MODEL_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/models/make_test_models.py")

# The PCD header checks and the instances' class names: the segmentation module alone.
semmap_add_test(semmap_segmentation_tests LABEL unit
  SOURCES unit/segmentation/pcd_header_test.cpp unit/segmentation/instance_names_test.cpp
  LIBS semmap_segmentation)
target_link_libraries(semmap_segmentation_tests PRIVATE semmap_pcl)

# Modules without PCL get their own programs, which build in seconds.
semmap_add_test(semmap_core_tests LABEL unit
  SOURCES unit/core/names_test.cpp
  LIBS semmap_core)

semmap_add_test(semmap_geometry_tests LABEL unit
  SOURCES
    unit/geometry/transform_test.cpp
    unit/geometry/frame_tree_test.cpp
    unit/geometry/pose_noise_test.cpp
  LIBS semmap_geometry)

semmap_add_test(semmap_nav_tests LABEL unit
  SOURCES
    unit/nav/occupancy_grid_test.cpp
    unit/nav/planner_test.cpp
    unit/nav/path_search_test.cpp
  LIBS semmap_nav)
target_link_libraries(semmap_nav_tests PRIVATE opencv_core opencv_imgcodecs)

semmap_add_test(semmap_mapping_tests LABEL unit
  SOURCES
    unit/mapping/semantic_map_test.cpp
    unit/mapping/objects_test.cpp
    unit/mapping/instances_test.cpp
    unit/mapping/map_io_test.cpp
    unit/mapping/session_test.cpp
    unit/mapping/navigation_test.cpp
  LIBS semmap_mapping semmap_sim)
target_link_libraries(semmap_mapping_tests PRIVATE semmap_octomap)

# Goals in words: regions, the grammar, the relations and the phrase table over the demo room.
semmap_add_test(semmap_language_tests LABEL unit
  SOURCES
    unit/language/region_test.cpp
    unit/language/relations_test.cpp
    unit/language/parser_test.cpp
    unit/language/phrase_table_test.cpp
    unit/language/region_goal_test.cpp
  LIBS semmap_language semmap_sim)

# Semantic relocalization: its steps, and localize() on rendered scenes.
semmap_add_test(semmap_localization_tests LABEL unit
  SOURCES
    unit/localization/hypotheses_test.cpp
    unit/localization/refine_test.cpp
    unit/localization/localize_test.cpp
    unit/localization/direct_kdtree_test.cpp
  LIBS semmap_localization semmap_sim semmap_pcl)

semmap_add_test(semmap_service_unit_tests PG LABEL unit
  SOURCES unit/server/server_units_test.cpp unit/server/lease_test.cpp
    unit/server/frame_decoder_test.cpp
  LIBS semmap_service semmap_client nlohmann_json::nlohmann_json)
target_link_libraries(semmap_service_unit_tests PRIVATE PkgConfig::SQLITE3 PNG::PNG)
# A database written by the service before its store kept rows of its own (schema 1), with the
# answers that service gave for it.
target_compile_definitions(semmap_service_unit_tests PRIVATE
  SEMMAP_V1_STORE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/v1-store")

semmap_add_test(semmap_integration_tests LABEL integration
  SOURCES integration/cabinet_test.cpp integration/instances_scene_test.cpp
  LIBS semmap_eval semmap_sim nlohmann_json::nlohmann_json)

# The service over HTTP: in this process, and as the real semmapd process.
semmap_add_test(semmap_server_tests PG LABEL integration
  SOURCES
    integration/server_test.cpp
    integration/server_process_test.cpp
    integration/bad_input_test.cpp
    integration/contract_test.cpp
    integration/segment_2d_test.cpp
    integration/hostile_test.cpp
    integration/language_route_test.cpp
    integration/localize_route_test.cpp
  LIBS semmap_service semmap_dataset semmap_sim nlohmann_json::nlohmann_json)
# yaml-cpp reads proto/openapi.yaml for the contract test; OpenCV paints the 2D tests' images.
target_link_libraries(semmap_server_tests PRIVATE PkgConfig::SQLITE3 semmap_octomap yaml-cpp
  opencv_core opencv_imgcodecs)
target_compile_definitions(semmap_server_tests PRIVATE
  SEMMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEMMAPD_PATH="$<TARGET_FILE:semmapd>"
  SEMMAP_PYTHON3="${SEMMAP_PYTHON3}"
  SEMMAP_MODEL_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/models/make_test_models.py")
add_dependencies(semmap_server_tests semmapd)
target_compile_definitions(semmap_integration_tests PRIVATE SEMMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# semmapd behind the shipped HAProxy front, under hostile connections; alone, since it bounds
# answer times.
semmap_add_test(semmap_front_tests SERIAL LABEL integration
  SOURCES integration/front_test.cpp
  LIBS semmap_service semmap_dataset semmap_sim nlohmann_json::nlohmann_json)
target_compile_definitions(semmap_front_tests PRIVATE
  SEMMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEMMAPD_PATH="$<TARGET_FILE:semmapd>")
add_dependencies(semmap_front_tests semmapd)

# Three semmapd replicas on one PostgreSQL behind the shipped balancer configuration; alone,
# since they bound take-over times.
semmap_add_test(semmap_fleet_tests PG SERIAL LABEL integration
  SOURCES integration/fleet_test.cpp
  LIBS semmap_service semmap_dataset semmap_sim nlohmann_json::nlohmann_json)
target_compile_definitions(semmap_fleet_tests PRIVATE
  SEMMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEMMAPD_PATH="$<TARGET_FILE:semmapd>"
  SEMMAP_CLI_PATH="$<TARGET_FILE:semmap>")
add_dependencies(semmap_fleet_tests semmapd semmap)

# The client library and the semmap CLI, against the service in process and the real semmapd.
semmap_add_test(semmap_client_tests LABEL integration
  SOURCES integration/client_test.cpp integration/cli_test.cpp integration/examples_test.cpp
  LIBS semmap_client semmap_service semmap_dataset semmap_sim nlohmann_json::nlohmann_json)
target_compile_definitions(semmap_client_tests PRIVATE
  SEMMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEMMAPD_PATH="$<TARGET_FILE:semmapd>"
  SEMMAP_CLI_PATH="$<TARGET_FILE:semmap>")
add_dependencies(semmap_client_tests semmapd semmap)

# The web viewer in Debian's Chromium (headless) against a real semmapd fed a synthetic
# sequence by the semmap CLI: the map, legend, objects and nearest query
# (web/test/viewer.test.mjs, web.viewer), and the regions and the ask box (web/test/ask.test.mjs,
# web.ask). They exit 77, a skip, when Chromium, playwright-core or the bundle is missing;
# without node the viewer is not built and the tests only say so.
foreach(web_test viewer ask)
  if(SEMMAP_WEB_DIR)
    add_test(NAME web.${web_test}
      COMMAND ${SEMMAP_NODE} ${PROJECT_SOURCE_DIR}/web/test/${web_test}.test.mjs)
    set_tests_properties(web.${web_test} PROPERTIES
      ENVIRONMENT "SEMMAPD=$<TARGET_FILE:semmapd>;SEMMAP_DATA=$<TARGET_FILE:semmap-data>;SEMMAP_CLI=$<TARGET_FILE:semmap>;SEMMAP_WEB_ROOT=${SEMMAP_WEB_DIR};PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1"
      LABELS "integration;browser" SKIP_RETURN_CODE 77 TIMEOUT 600)
  else()
    add_test(NAME web.${web_test} COMMAND sh -c
      "echo 'SKIP: node and npm are missing, so the web viewer was not built (scripts/install-deps.sh)'; exit 77")
    set_tests_properties(web.${web_test} PROPERTIES LABELS "integration;browser" SKIP_RETURN_CODE 77)
  endif()
endforeach()

# The viewer's drawing of localized events, its pure parts (web/src/localize.js) in node alone.
if(SEMMAP_NODE)
  add_test(NAME web.localize
    COMMAND ${SEMMAP_NODE} --test ${PROJECT_SOURCE_DIR}/web/test/localize.test.mjs)
  set_tests_properties(web.localize PROPERTIES LABELS "unit" TIMEOUT 60)
endif()

# Recorded sequences in every layout the dataset readers take, written from the synthetic scene
# (the bag with rosbag's own API) and replayed through MappingSession.
# exp1 and the map evaluation read them too; PCL writes the ScanNet scene's mesh.
semmap_add_test(semmap_dataset_tests LABEL unit
  SOURCES unit/dataset/recording_test.cpp unit/recording/image_io_test.cpp
  LIBS semmap_eval semmap_dataset semmap_sim nlohmann_json::nlohmann_json)
target_link_libraries(semmap_dataset_tests PRIVATE opencv_core opencv_imgcodecs semmap_rosbag
  semmap_pcl)
target_compile_definitions(semmap_dataset_tests PRIVATE SEMMAP_EVAL_PATH="$<TARGET_FILE:semmap-eval>")
add_dependencies(semmap_dataset_tests semmap-eval)
# The recording module's private image codecs are tested against OpenCV's.
target_include_directories(semmap_dataset_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/recording)
target_include_directories(semmap_localization_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/localization)

# The module order holds for includes as CMake holds it for links (cmake/SemmapLayers.cmake).
add_test(NAME layers.includes
  COMMAND ${SEMMAP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py ${PROJECT_SOURCE_DIR}
          "${SEMMAP_LAYERS}")
set_tests_properties(layers.includes PROPERTIES LABELS unit)

# The CLI, replay included, links no PCL, OpenCV or OctoMap.
add_test(NAME cli.links
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_links.sh $<TARGET_FILE:semmap>)
set_tests_properties(cli.links PROPERTIES LABELS unit TIMEOUT 60)

# The client stands alone, installed: cmake --install into a temporary prefix; a project of
# one's own builds against find_package(semmap) and pkg-config semmap-client without PCL, OpenCV
# or OctoMap, links none of them, and talks to the installed semmapd.
add_test(NAME client.standalone
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/client_project.sh ${PROJECT_SOURCE_DIR}
          ${PROJECT_BINARY_DIR})
set_tests_properties(client.standalone PROPERTIES LABELS integration TIMEOUT 300
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")

# The Python client (client/python/) with Debian's python3-pytest against real semmapd
# processes: every route, frames from arrays and files, errors, retries, the event stream across
# a restart, replay() of the recorded cabinet and the example scripts.
add_test(NAME client.python
  COMMAND ${SEMMAP_PYTHON3} -m pytest -q -p no:cacheprovider -rs
          ${PROJECT_SOURCE_DIR}/client/python/tests)
set_tests_properties(client.python PROPERTIES LABELS integration TIMEOUT 900
  ENVIRONMENT "SEMMAPD=$<TARGET_FILE:semmapd>;SEMMAP_TEST_DATA_DIR=${SEMMAP_TEST_DATA_DIR};PYTHONDONTWRITEBYTECODE=1")

# The Debian packages (cpack -G DEB): contents, dpkg-shlibdeps dependencies, the unpacked
# server package's semmapd serving its viewer, a project built against the unpacked client
# package, and systemd-analyze verify of the unit.
add_test(NAME packaging.deb
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/packaging.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(packaging.deb PROPERTIES LABELS integration TIMEOUT 900
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
