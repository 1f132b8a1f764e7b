# One binary for the daemon's unit tests: session logic on a fake link and its rooms on their own, links over the
# local transport, config, control server, the hidraw bus scan.
add_executable(legcal_daemon_tests session_test.cpp session_parts_test.cpp daemon_test.cpp hidraw_sysfs_test.cpp)
target_link_libraries(legcal_daemon_tests PRIVATE legcal_daemon_core legcal_daemon_client legcal_sim GTest::gtest_main
                      legcal_warnings)
legcal_glue_target(legcal_daemon_tests)
gtest_discover_tests(legcal_daemon_tests DISCOVERY_TIMEOUT 60 TEST_PREFIX daemon.)
