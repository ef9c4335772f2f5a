# Installs semmapd's systemd unit and configuration file for the prefix being installed to
# (cmake --install --prefix P, or /usr for the Debian packages), run by install(SCRIPT): the
# unit under <prefix>/lib/systemd/system naming <prefix>/bin/semmapd, the configuration in
# /etc/semmap for the /usr prefix and in <prefix>/etc/semmap otherwise. An existing
# configuration file is kept: it is the operator's.
# Needs SEMMAP_SOURCE_DIR, SEMMAP_BINARY_DIR and SEMMAP_INSTALL_BINDIR.
set(prefix "${CMAKE_INSTALL_PREFIX}")
if(prefix STREQUAL "/usr")
  set(SEMMAP_ETC_DIR "/etc")
else()
  set(SEMMAP_ETC_DIR "${prefix}/etc")
endif()
set(SEMMAP_BIN_DIR "${prefix}/${SEMMAP_INSTALL_BINDIR}")
# One staging folder per destination, so that installs into several prefixes at once (the tests
# do) do not write each other's unit.
string(MD5 destination "$ENV{DESTDIR}${prefix}")
set(staged "${SEMMAP_BINARY_DIR}/install/unit-${destination}")
configure_file("${SEMMAP_SOURCE_DIR}/packaging/semmapd.service.in" "${staged}/semmapd.service"
  @ONLY)
file(INSTALL "${staged}/semmapd.service" DESTINATION "${prefix}/lib/systemd/system")
file(REMOVE_RECURSE "${staged}")
if(EXISTS "$ENV{DESTDIR}${SEMMAP_ETC_DIR}/semmap/semmapd.json")
  message(STATUS "Keeping: $ENV{DESTDIR}${SEMMAP_ETC_DIR}/semmap/semmapd.json")
else()
  file(INSTALL "${SEMMAP_SOURCE_DIR}/packaging/semmapd.json"
    DESTINATION "${SEMMAP_ETC_DIR}/semmap")
endif()
