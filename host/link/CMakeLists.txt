# Links to the hub: hidapi (both backends, loaded at run time), SocketCAN, the sim hub's local socket; device
# discovery (sim directory, libusb hotplug, CAN bus scan).
find_package(PkgConfig REQUIRED)
# hidapi is dlopen()ed (hidapi.hpp says why); the packages are required so both backends exist at run time.
pkg_check_modules(HIDAPI_HIDRAW REQUIRED hidapi-hidraw)
pkg_check_modules(HIDAPI_LIBUSB REQUIRED hidapi-libusb)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

add_library(legcal_host_link STATIC src/links.cpp src/local_socket.cpp src/hidapi.cpp src/socketcan.cpp
                                    src/discovery.cpp src/hidraw_sysfs.cpp)
find_package(Threads REQUIRED)
target_include_directories(legcal_host_link PUBLIC include)
target_link_libraries(legcal_host_link PUBLIC legcal::common PUBLIC Threads::Threads PRIVATE PkgConfig::LIBUSB ${CMAKE_DL_LIBS} legcal_warnings)
