# Simulation ports and fakes for host tests and the sim board (standard library allowed; never linked into the MCU
# image).
add_library(legcal_hal_sim STATIC
  flash_emulator.cpp
)
target_include_directories(legcal_hal_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(legcal_hal_sim PUBLIC legcal::hal PRIVATE legcal_warnings)
