find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(body)

# The recording simulator on top of the body model: sensor errors, sample-time errors, orientation-output errors,
# the truth JSON and the `simulate` command. The ground truth for calibration tests and `legcal eval`.
add_library(legcal_sim STATIC
  src/recording.cpp
  src/sensor_errors.cpp
  src/orientation_errors.cpp
  src/noise.cpp
  src/presets.cpp
  src/truth_json.cpp
  src/table1.cpp
  src/body_options.cpp
  src/sim_cli.cpp)
target_include_directories(legcal_sim PUBLIC include PRIVATE src)
target_link_libraries(legcal_sim
  PUBLIC legcal_body legcal_host_io Eigen3::Eigen nlohmann_json::nlohmann_json CLI11::CLI11
  PRIVATE legcal_warnings)
legcal_glue_sources(src/sim_cli.cpp src/body_options.cpp)  # the simulate command and the body options
