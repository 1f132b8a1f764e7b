# Firmware tests on the host: drivers against the register-level emulators of hal/sim, on a virtual clock.
# Add a file named *_test.cpp here and it becomes part of the binary.
file(GLOB LEGCAL_FIRMWARE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(legcal_firmware_tests ${LEGCAL_FIRMWARE_TEST_SOURCES})
target_link_libraries(legcal_firmware_tests PRIVATE legcal_fw_drivers legcal_hal_sim GTest::gtest_main legcal_warnings)
gtest_discover_tests(legcal_firmware_tests DISCOVERY_TIMEOUT 60)
