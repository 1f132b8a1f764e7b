# Recording I/O (CSV interchange, recording files, hub windows, x-io import, atomic file writes) shared by the CLI,
# the host boards of the firmware, the simulator and the tests.
find_package(nlohmann_json 3 REQUIRED)
add_library(legcal_host_io STATIC src/csv.cpp src/file.cpp src/hex.cpp src/rec_file.cpp src/replay_window.cpp src/xio_import.cpp)
target_include_directories(legcal_host_io PUBLIC include)
target_link_libraries(legcal_host_io PUBLIC legcal::common PRIVATE nlohmann_json::nlohmann_json legcal::version legcal_warnings)
