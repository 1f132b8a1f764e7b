# legcal-lab: simulate, eval, bench fusion, import-qmt (the simulator, the evaluation and the dataset readers).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(legcal-lab main.cpp bench_command.cpp)
target_link_libraries(legcal-lab PRIVATE legcal_sim legcal_eval legcal_datasets legcal_host_fusion CLI11::CLI11
                      nlohmann_json::nlohmann_json legcal_warnings)
target_include_directories(legcal-lab PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# `legcal-lab bench fusion` looks for BROAD beside the repository by default (the shared data folder's broad/).
target_compile_definitions(legcal-lab PRIVATE LEGCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_precompile_headers(legcal-lab PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)  # see host/cli
legcal_glue_target(legcal-lab)
