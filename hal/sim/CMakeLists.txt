# hal/sim: the sim port's fakes, host only: register-level emulators of the IMU chips, a virtual clock, an SPI
# bridge onto an emulator. Tests and the sim board link it; firmware never does.
add_library(legcal_hal_sim STATIC
  src/icm20948_emulator.cpp
  src/spi_register_bridge.cpp)
add_library(legcal::hal_sim ALIAS legcal_hal_sim)
target_include_directories(legcal_hal_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(legcal_hal_sim PUBLIC legcal::hal PRIVATE legcal_warnings)
