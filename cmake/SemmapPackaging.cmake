# Debian packages with CPack (`cpack -G DEB` in the build folder), one per install component
# (cmake/SemmapInstall.cmake):
#   semmap-server         semmapd, the viewer, the systemd unit and /etc/semmap/semmapd.json
#   semmap-tools          the semmap CLI and semmap-eval
#   libsemmap-client-dev  the client's headers, static libraries, CMake package and .pc file
# Runtime dependencies come from dpkg-shlibdeps. The -dev package holds static libraries only,
# so what its users compile and link against (Eigen, nlohmann-json, cpp-httplib, libpng) is
# named.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME semmap)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "semmap")
set(CPACK_PACKAGE_CONTACT "semmap maintainers <maintainers@semmap.invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "semantic 3D map server for robots")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
# DESTDIR staging, so that the install scripts see the /usr prefix and /etc lands in /etc.
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL server tools client)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS OFF)

set(CPACK_DEBIAN_SERVER_PACKAGE_NAME semmap-server)
set(CPACK_DEBIAN_SERVER_PACKAGE_SECTION net)
set(CPACK_COMPONENT_SERVER_DESCRIPTION
  "semmapd, the semantic 3D map server, as a systemd service\n"
  "Builds semantic OctoMaps and object maps from posted RGB-D frames and their instance masks\n"
  "and answers object, nearest-object and navigation-goal queries over HTTP. Includes the\n"
  "web viewer and a hardened systemd unit (semmapd.service) reading /etc/semmap/semmapd.json.")
set(CPACK_DEBIAN_SERVER_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/packaging/conffiles)

set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME semmap-tools)
set(CPACK_COMPONENT_TOOLS_DESCRIPTION
  "semmap command-line client and evaluation tools\n"
  "semmap drives a semmapd from the shell (sessions, replays of recorded sequences, queries,\n"
  "map export and import); semmap-eval measures segmentation, mapping and localization.")

set(CPACK_DEBIAN_CLIENT_PACKAGE_NAME libsemmap-client-dev)
set(CPACK_DEBIAN_CLIENT_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_CLIENT_PACKAGE_DEPENDS
  "libeigen3-dev (>= 3.3), nlohmann-json3-dev (>= 3), libcpp-httplib-dev, libpng-dev")
set(CPACK_COMPONENT_CLIENT_DESCRIPTION
  "C++ client library of semmapd (development files)\n"
  "Typed calls for every route of semmapd's API, with retries that never post a frame twice.\n"
  "find_package(semmap CONFIG) gives semmap::client; pkg-config semmap-client. Needs no PCL,\n"
  "OpenCV or OctoMap.")

include(CPack)
