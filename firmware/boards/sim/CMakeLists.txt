# legcal-hub-sim: the whole hub as a host process on a local socket (the demo's and the daemon tests' device).
add_executable(legcal-hub-sim main.cpp)
target_link_libraries(legcal-hub-sim PRIVATE legcal_firmware_boards legcal::version legcal_warnings)
