add_executable(legcal main.cpp calibrate_command.cpp compare_command.cpp rec_commands.cpp)
target_link_libraries(legcal PRIVATE legcal_host_calib legcal_sim CLI11::CLI11 nlohmann_json::nlohmann_json
                      legcal_warnings)
target_include_directories(legcal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
