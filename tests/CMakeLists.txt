find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(unit)

add_test(NAME cli.simulate_calibrate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/simulate_calibrate.sh $<TARGET_FILE:legcal>)
add_test(NAME cli.fuse_calibrate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/fuse_calibrate.sh $<TARGET_FILE:legcal>)

# The Cortex-M4F test image (built by the cortex-m4f preset) under QEMU; skipped when that build is absent.
add_test(NAME target.qemu_image COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_target_image.sh)
set_tests_properties(target.qemu_image PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
