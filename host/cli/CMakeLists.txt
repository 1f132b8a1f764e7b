add_executable(legcal main.cpp calibrate_command.cpp compare_command.cpp fuse_command.cpp bench_command.cpp)
target_link_libraries(legcal PRIVATE legcal_host_calib legcal_host_fusion legcal_sim legcal_eval legcal_datasets CLI11::CLI11 nlohmann_json::nlohmann_json
                      legcal::version legcal_warnings)
target_sources(legcal PRIVATE rec_commands.cpp replay_command.cpp)  # export, import; replay, import-xio
target_sources(legcal PRIVATE daemon_commands.cpp)  # devices, status, push, show, record; calibrate via legcald
target_link_libraries(legcal PRIVATE legcal_daemon_client)
target_include_directories(legcal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# `legcal bench fusion` looks for BROAD beside the repository by default (../shared/data/broad).
target_compile_definitions(legcal PRIVATE LEGCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# CLI11 and nlohmann/json are most of each command file's compile time: parsed once per build for the whole target.
target_precompile_headers(legcal PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)
legcal_glue_target(legcal)
