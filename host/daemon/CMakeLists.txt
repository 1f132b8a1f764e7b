# legcald: device manager + control server (legcal_daemon_core, also used by the tests and the benchmark) and
# the executable. The control client (for the CLI) is a separate small library.
find_package(spdlog REQUIRED)

add_library(legcal_daemon_core STATIC src/config.cpp src/manager.cpp src/request.cpp src/server.cpp)
target_include_directories(legcal_daemon_core PUBLIC include)
target_link_libraries(legcal_daemon_core PUBLIC legcal_host_session legcal_host_link legcal_daemon_client spdlog::spdlog PRIVATE legcal::version legcal_warnings)
target_precompile_headers(legcal_daemon_core PRIVATE <nlohmann/json.hpp> <spdlog/spdlog.h>)  # see host/cli

add_executable(legcald src/main.cpp)
target_link_libraries(legcald PRIVATE legcal_daemon_core CLI11::CLI11 legcal::version legcal_warnings)
legcal_glue_target(legcald)

add_library(legcal_daemon_client STATIC src/client.cpp)
target_include_directories(legcal_daemon_client PUBLIC include)
target_link_libraries(legcal_daemon_client PUBLIC nlohmann_json::nlohmann_json legcal::common PRIVATE legcal_warnings)
