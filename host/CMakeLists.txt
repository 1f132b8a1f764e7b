find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Recording I/O (CSV interchange) shared by the CLI, the simulator and the tests.
add_library(legcal_host_io STATIC io/src/csv.cpp io/src/file.cpp io/src/rec_file.cpp io/src/replay_window.cpp
            io/src/xio_import.cpp)
target_include_directories(legcal_host_io PUBLIC io/include)
target_link_libraries(legcal_host_io PUBLIC legcal::common PRIVATE nlohmann_json::nlohmann_json legcal::version legcal_warnings)

add_subdirectory(fusion)
add_subdirectory(calib)
add_subdirectory(link)
add_subdirectory(session)
add_subdirectory(daemon)
add_subdirectory(cli)
