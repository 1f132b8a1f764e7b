# legcald: device manager + control server (legcal_daemon_core, also used by the tests and the benchmark) and
# the executable. The control client (for the CLI) is a separate small library.
find_package(spdlog REQUIRED)

add_library(legcal_daemon_core STATIC src/config.cpp src/manager.cpp src/request.cpp src/server.cpp)
target_sources(legcal_daemon_core PRIVATE src/http_listen.cpp)  # the `http` value (no HTTP library)
target_include_directories(legcal_daemon_core PUBLIC include)
target_link_libraries(legcal_daemon_core PUBLIC legcal_host_session legcal_host_link legcal_daemon_client spdlog::spdlog PRIVATE legcal::version legcal_warnings)
target_precompile_headers(legcal_daemon_core PRIVATE <nlohmann/json.hpp> <spdlog/spdlog.h>)  # see host/cli

# The HTTP server (/metrics, the dashboard and its API): cpp-httplib (Debian's libcpp-httplib, a shared library; its pkg-config flags).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LEGCAL_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# The dashboard's page (host/daemon/web: HTML, JS, CSS as they are, no build step) as byte arrays in legcald.
set(LEGCAL_WEB_FILES index.html app.js style.css)
list(TRANSFORM LEGCAL_WEB_FILES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/web/ OUTPUT_VARIABLE legcal_web_paths)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/web "-DFILES=${LEGCAL_WEB_FILES}"
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_web.cmake
  DEPENDS ${legcal_web_paths} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_web.cmake
  COMMENT "Embedding the dashboard (host/daemon/web)"
  VERBATIM)
add_library(legcal_daemon_http STATIC src/http.cpp src/metrics.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_link_libraries(legcal_daemon_http PUBLIC legcal_daemon_core PRIVATE PkgConfig::LEGCAL_HTTPLIB legcal::version
                      legcal_warnings)

add_executable(legcald src/main.cpp)
target_link_libraries(legcald PRIVATE legcal_daemon_core legcal_daemon_http CLI11::CLI11 legcal::version legcal_warnings)
legcal_glue_target(legcald)

add_library(legcal_daemon_client STATIC src/client.cpp)
target_include_directories(legcal_daemon_client PUBLIC include)
target_link_libraries(legcal_daemon_client PUBLIC nlohmann_json::nlohmann_json legcal::common PRIVATE legcal_warnings)
