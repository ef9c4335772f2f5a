# What `cmake --install` puts where, in three components that the Debian packages follow
# (cmake/SemmapPackaging.cmake):
#   server: semmapd, the viewer (share/semmap/web, where semmapd looks by default), the systemd
#           unit (lib/systemd/system/semmapd.service) and its configuration
#           (/etc/semmap/semmapd.json for the /usr prefix, <prefix>/etc/semmap/ otherwise)
#   tools:  the semmap CLI and semmap-eval
#   client: the client's headers and static libraries with what they stand on (proto, geometry,
#           core: no PCL, OpenCV or OctoMap), the CMake package semmap::client and
#           semmap-client.pc
include(CMakePackageConfigHelpers)

install(TARGETS semmapd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT server)
if(SEMMAP_WEB_DIR)
  install(DIRECTORY ${SEMMAP_WEB_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/semmap/web
          COMPONENT server)
endif()
# The front for exposed deployments and the balancer of a fleet (HAProxy), as examples beside
# the service's files.
install(FILES ${PROJECT_SOURCE_DIR}/packaging/haproxy/semmap-front.cfg
              ${PROJECT_SOURCE_DIR}/packaging/haproxy/semmap-fleet.cfg
        DESTINATION ${CMAKE_INSTALL_DATADIR}/semmap/haproxy COMPONENT server)
install(CODE "set(SEMMAP_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")
  set(SEMMAP_BINARY_DIR \"${PROJECT_BINARY_DIR}\")
  set(SEMMAP_INSTALL_BINDIR \"${CMAKE_INSTALL_BINDIR}\")" COMPONENT server)
install(SCRIPT ${CMAKE_CURRENT_LIST_DIR}/install/install_unit.cmake COMPONENT server)
install(TARGETS semmap semmap-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)

# The client. Its consumers link semmap::client; the other targets come with it. semmap_options
# is exported too: it is a link-only dependency of the static libraries and carries the
# sanitizers' link flags when the libraries were built with them (nothing otherwise).
set_target_properties(semmap_client PROPERTIES EXPORT_NAME client)
set_target_properties(semmap_proto PROPERTIES EXPORT_NAME proto)
set_target_properties(semmap_geometry PROPERTIES EXPORT_NAME geometry)
set_target_properties(semmap_core PROPERTIES EXPORT_NAME core)
set_target_properties(semmap_options PROPERTIES EXPORT_NAME options)
install(TARGETS semmap_client semmap_proto semmap_geometry semmap_core semmap_options
  EXPORT semmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT client)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/client/include/ ${PROJECT_SOURCE_DIR}/proto/include/
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT client FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/semmap/core ${PROJECT_SOURCE_DIR}/include/semmap/geometry
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/semmap COMPONENT client FILES_MATCHING PATTERN "*.h")

set(semmap_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/semmap)
install(EXPORT semmapTargets NAMESPACE semmap:: DESTINATION ${semmap_cmake_dir} COMPONENT client)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/install/semmapConfig.cmake.in
  ${CMAKE_BINARY_DIR}/install/semmapConfig.cmake INSTALL_DESTINATION ${semmap_cmake_dir})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/install/semmapConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/install/semmapConfig.cmake
              ${CMAKE_BINARY_DIR}/install/semmapConfigVersion.cmake
  DESTINATION ${semmap_cmake_dir} COMPONENT client)

# pkg-config: the libraries lowest last; httplib is in Requires (not Requires.private) since the
# libraries are static and their users link it.
set(SEMMAP_PC_LINK_FLAGS "")
if(SEMMAP_SANITIZE)
  set(SEMMAP_PC_LINK_FLAGS "-fsanitize=address,undefined")
endif()
# The prefix from the file's own folder, so that an installed tree may move.
file(RELATIVE_PATH SEMMAP_PC_PREFIX_REL /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" SEMMAP_PC_PREFIX_REL "${SEMMAP_PC_PREFIX_REL}")
configure_file(${CMAKE_CURRENT_LIST_DIR}/install/semmap-client.pc.in
  ${CMAKE_BINARY_DIR}/install/semmap-client.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/install/semmap-client.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT client)
