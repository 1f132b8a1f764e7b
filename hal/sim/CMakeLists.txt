# The sim port: register-level emulators, a virtual clock, flash with power cuts, and the local-socket "wires".
# Host only (POSIX sockets); the sim board and the firmware tests link it.
add_library(legcal_hal_sim STATIC src/socket_ports.cpp)
target_include_directories(legcal_hal_sim PUBLIC include)
target_link_libraries(legcal_hal_sim PUBLIC legcal::hal PRIVATE legcal_warnings)
