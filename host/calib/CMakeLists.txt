# The host's calibration front end: recording -> frames -> common/ pipeline -> JSON. The common/ templates are
# instantiated here once (double and float), so the heavy Eigen code compiles in one translation unit.
add_library(legcal_host_calib STATIC src/adapt.cpp src/calibration.cpp src/input_checks.cpp src/pipeline_double.cpp src/pipeline_float.cpp)
target_include_directories(legcal_host_calib PUBLIC include)
target_link_libraries(legcal_host_calib PUBLIC legcal::common legcal_calib_float legcal_host_io legcal_host_fusion nlohmann_json::nlohmann_json
                      PRIVATE legcal_warnings)
legcal_heavy_instantiation(src/pipeline_double.cpp src/pipeline_float.cpp)
