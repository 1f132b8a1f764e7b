# The product CLI: no simulator, evaluation or dataset readers (those are legcal-lab's, tools/lab).
add_executable(legcal main.cpp calibrate_command.cpp compare_command.cpp fuse_command.cpp)
target_link_libraries(legcal PRIVATE legcal_host_calib legcal_host_fusion CLI11::CLI11 nlohmann_json::nlohmann_json
                      legcal_warnings)
target_sources(legcal PRIVATE rec_commands.cpp replay_command.cpp)  # export, import; replay, import-xio
target_sources(legcal PRIVATE daemon_commands.cpp)  # devices, status, push, show, record; calibrate via legcald
target_link_libraries(legcal PRIVATE legcal_daemon_client)
target_include_directories(legcal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# CLI11 and nlohmann/json are most of each command file's compile time: parsed once per build for the whole target.
target_precompile_headers(legcal PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)
legcal_glue_target(legcal)
