# Boards: the only place that names concrete ports. Each is an executable that builds the ports and one Hub.
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(cortex-m4f)
endif()
