# What the host boards share: clock, local-socket transport, NV (RAM or file), command line, main loop. Host only
# (standard library, POSIX, CLI11, host/io's files); no simulator: the emulated IMUs on the simulated wearer are the
# sim board's (boards/sim).
find_package(CLI11 REQUIRED)
add_library(legcal_firmware_boards STATIC src/host_board.cpp)
target_include_directories(legcal_firmware_boards PUBLIC include)
find_package(Threads REQUIRED)
target_link_libraries(legcal_firmware_boards
  PUBLIC legcal_firmware_app legcal_firmware_drivers legcal_hal_sim legcal_hal_linux legcal_host_io CLI11::CLI11
         Threads::Threads
  PRIVATE legcal_warnings)
