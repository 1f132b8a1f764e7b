# legcal-hub-linux: the hub application on a Linux hub / the HIL guest (SocketCAN, USB gadget HID).
add_executable(legcal-hub-linux main.cpp)
target_link_libraries(legcal-hub-linux PRIVATE legcal_firmware_boards legcal_hal_linux legcal_warnings)
legcal_glue_sources(main.cpp)  # the command line; the board loop is in legcal_firmware_boards
