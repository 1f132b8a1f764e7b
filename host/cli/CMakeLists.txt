add_executable(legcal main.cpp calibrate_command.cpp compare_command.cpp)
target_link_libraries(legcal PRIVATE legcal_host_calib legcal_sim legcal_eval CLI11::CLI11 nlohmann_json::nlohmann_json
                      legcal_warnings)
target_sources(legcal PRIVATE rec_commands.cpp)  # export, import
target_include_directories(legcal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
