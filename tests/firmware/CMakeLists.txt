# Firmware code on the host: storage, drivers and app logic against the hal/sim emulators. One binary; every
# *_test.cpp here joins it.
file(GLOB LEGCAL_FIRMWARE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(NOT TARGET legcal_hal_linux)
  list(FILTER LEGCAL_FIRMWARE_TEST_SOURCES EXCLUDE REGEX "linux_[^/]*_test\\.cpp$")
endif()
add_executable(legcal_firmware_tests ${LEGCAL_FIRMWARE_TEST_SOURCES})
target_link_libraries(legcal_firmware_tests PRIVATE GTest::gtest_main legcal_fw_storage legcal_hal_sim legcal_warnings)
if(TARGET legcal_hal_linux)
  target_link_libraries(legcal_firmware_tests PRIVATE legcal_hal_linux)
endif()
gtest_discover_tests(legcal_firmware_tests DISCOVERY_TIMEOUT 60)
