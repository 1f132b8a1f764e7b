# Boards: the only place that names concrete ports. Each is an executable that builds the ports and one Hub.
# A cross build makes the MCU image; a host build makes the sim board (and the Linux board on Linux), which share
# boards/common.
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(cortex-m4f)
elseif(LEGCAL_HOST)
  add_subdirectory(common)
  add_subdirectory(sim)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    add_subdirectory(linux)
  endif()
endif()
