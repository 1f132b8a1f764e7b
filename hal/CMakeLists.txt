# hal/: the interfaces (header-only, depend on common/ only) and the ports, each its own CMake target. Application
# code links legcal_hal; only a board links a port.
add_library(legcal_hal INTERFACE)
add_library(legcal::hal ALIAS legcal_hal)
target_include_directories(legcal_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(legcal_hal INTERFACE legcal::common)

# Ports. sim/ is host-only (standard library, POSIX sockets); linux/ needs Linux headers; cortex_m/ is the MCU's.
if(LEGCAL_HOST)
  add_subdirectory(sim)
endif()
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_subdirectory(linux)
endif()
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(cortex_m)
endif()
