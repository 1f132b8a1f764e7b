# hal/: the interfaces (header-only, depend on common/ only) and the ports, each its own CMake target. Application
# code links legcal_hal; only a board links a port.
add_library(legcal_hal INTERFACE)
add_library(legcal::hal ALIAS legcal_hal)
target_include_directories(legcal_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(legcal_hal INTERFACE legcal::common)

# The sim port uses the host's standard library (the emulators' access logs); it is not part of a cross build.
if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(sim)
endif()
