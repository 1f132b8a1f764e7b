# The simulator's tests: body kinematics, artefacts, motions, sensors, recordings, the simulate command, the
# realistic evaluation.
add_executable(legcal_sim_tests
  kinematics_test.cpp
  artefact_kinematics_test.cpp
  artefacts_test.cpp
  motions_test.cpp
  sensors_test.cpp
  recording_test.cpp
  cli_test.cpp
  realistic_eval_test.cpp)
target_link_libraries(legcal_sim_tests PRIVATE legcal_sim legcal_eval GTest::gtest_main legcal_warnings)
target_compile_definitions(legcal_sim_tests PRIVATE LEGCAL_SIM_TEST_TMPDIR="${CMAKE_CURRENT_BINARY_DIR}")
gtest_discover_tests(legcal_sim_tests DISCOVERY_TIMEOUT 60)
