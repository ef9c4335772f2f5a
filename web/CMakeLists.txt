# The web viewer: three.js and esbuild from the npm registry (web/package-lock.json), bundled
# into ${CMAKE_BINARY_DIR}/share/semmap/web, a folder that holds the viewer's files and nothing
# else, which semmapd serves at / (bin/../share/semmap/web, as installed; --web-root).
find_program(SEMMAP_NODE node)
find_program(SEMMAP_NPM npm)
if(NOT SEMMAP_NODE OR NOT SEMMAP_NPM)
  message(STATUS "semmap: node or npm not found: the web viewer is not built and semmapd serves "
                 "a page of links at / (scripts/install-deps.sh installs them)")
  return()
endif()

set(SEMMAP_WEB_DIR ${CMAKE_BINARY_DIR}/share/semmap/web PARENT_SCOPE)
set(web_out ${CMAKE_BINARY_DIR}/share/semmap/web)
# npm ci writes node_modules/.package-lock.json last: it stands for a complete install.
set(installed ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/.package-lock.json)
add_custom_command(
  OUTPUT ${installed}
  COMMAND ${CMAKE_COMMAND} -E env PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1
          ${SEMMAP_NPM} ci --prefer-offline --no-audit --no-fund --loglevel=error
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${CMAKE_CURRENT_SOURCE_DIR}/package.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "npm ci: the viewer's packages (three, esbuild, playwright-core)"
  VERBATIM)

file(GLOB web_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
add_custom_command(
  OUTPUT ${web_out}/index.html ${web_out}/assets/viewer.js ${web_out}/assets/viewer.css
  COMMAND ${SEMMAP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs --out ${web_out}
  DEPENDS ${installed} ${web_sources} ${CMAKE_CURRENT_SOURCE_DIR}/index.html
          ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "esbuild: bundling the viewer into ${web_out}"
  VERBATIM)
add_custom_target(semmap_web ALL
  DEPENDS ${web_out}/index.html ${web_out}/assets/viewer.js ${web_out}/assets/viewer.css)
