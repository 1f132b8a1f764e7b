# legcal-hub-sim: the whole hub as a host process on a local socket (the demo's and the daemon tests' device): three
# emulated ICM-20948s worn by the simulator's body model (tools/sim), the one board that links the simulator.
add_executable(legcal-hub-sim main.cpp src/emulated_imus.cpp)
target_include_directories(legcal-hub-sim PRIVATE include)
target_link_libraries(legcal-hub-sim PRIVATE legcal_firmware_boards legcal_sim legcal_warnings)
legcal_glue_sources(main.cpp)  # the command line; the board loop is in legcal_firmware_boards
