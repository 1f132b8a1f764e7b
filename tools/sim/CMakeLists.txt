find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Lower-body IMU simulator with exact kinematics: the ground truth for calibration tests and `legcal eval`.
add_library(legcal_sim STATIC src/simulator.cpp src/sim_cli.cpp)
target_include_directories(legcal_sim PUBLIC include)
target_link_libraries(legcal_sim
  PUBLIC legcal_host_io Eigen3::Eigen nlohmann_json::nlohmann_json CLI11::CLI11
  PRIVATE legcal_warnings)

# The simulator's tests live in tests/unit/sim; hooked in here until tests/unit/CMakeLists.txt adds them.
find_package(GTest)
if((TARGET GTest::gtest OR GTest_FOUND) AND NOT TARGET legcal_sim_tests)
  include(GoogleTest)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/unit/sim ${CMAKE_CURRENT_BINARY_DIR}/sim_tests)
endif()
