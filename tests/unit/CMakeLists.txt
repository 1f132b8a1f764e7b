# One binary for the unit and pipeline tests (fewer, larger binaries link and start faster), plus the no-heap
# proof, which must own operator new and malloc.
file(GLOB LEGCAL_UNIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(REMOVE_ITEM LEGCAL_UNIT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/nomalloc_test.cpp)
add_executable(legcal_unit_tests ${LEGCAL_UNIT_SOURCES})
target_link_libraries(legcal_unit_tests PRIVATE legcal_host_calib legcal_sim legcal_eval legcal_firmware_sensing GTest::gtest_main
                      legcal_warnings)
# The dataset readers' tests write MAT files of their own with libmatio.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
target_link_libraries(legcal_unit_tests PRIVATE legcal_datasets PkgConfig::MATIO)
gtest_discover_tests(legcal_unit_tests DISCOVERY_TIMEOUT 60)

add_executable(legcal_nomalloc_test nomalloc_test.cpp)
target_link_libraries(legcal_nomalloc_test PRIVATE legcal_host_calib legcal_sim legcal_warnings)
add_test(NAME nomalloc.solver_preprocess_calibrate COMMAND legcal_nomalloc_test)
# Small committed fixtures (tests/data), found by absolute path whatever the working directory of the test run.
target_compile_definitions(legcal_unit_tests PRIVATE LEGCAL_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
legcal_no_debug_info(common_solver_test.cpp common_models_test.cpp)

add_subdirectory(sim)
