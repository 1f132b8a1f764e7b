# legcald: device manager + control server (legcal_daemon_core, also used by the tests and the benchmark) and
# the executable. The control client (for the CLI) is a separate small library.
find_package(spdlog REQUIRED)

add_library(legcal_daemon_core STATIC src/config.cpp src/manager.cpp src/request.cpp src/server.cpp)
target_sources(legcal_daemon_core PRIVATE src/http_listen.cpp)  # the `http` value (no HTTP library)
target_include_directories(legcal_daemon_core PUBLIC include)
target_link_libraries(legcal_daemon_core PUBLIC legcal_host_session legcal_host_link legcal_daemon_client spdlog::spdlog PRIVATE legcal::version legcal_warnings)
target_precompile_headers(legcal_daemon_core PRIVATE <nlohmann/json.hpp> <spdlog/spdlog.h>)  # see host/cli

# The HTTP server (/metrics): cpp-httplib (Debian's libcpp-httplib, a shared library; its pkg-config flags).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LEGCAL_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(legcal_daemon_http STATIC src/http.cpp src/metrics.cpp)
target_link_libraries(legcal_daemon_http PUBLIC legcal_daemon_core PRIVATE PkgConfig::LEGCAL_HTTPLIB legcal::version
                      legcal_warnings)

add_executable(legcald src/main.cpp)
target_link_libraries(legcald PRIVATE legcal_daemon_core legcal_daemon_http CLI11::CLI11 legcal::version legcal_warnings)
legcal_glue_target(legcald)

add_library(legcal_daemon_client STATIC src/client.cpp)
target_include_directories(legcal_daemon_client PUBLIC include)
target_link_libraries(legcal_daemon_client PUBLIC nlohmann_json::nlohmann_json legcal::common PRIVATE legcal_warnings)
