# The hub application (board-independent): commands, sampling, fusion, streaming, NV, on-hub recalibration.
add_library(legcal_fw_app STATIC src/hub.cpp src/recal.cpp)
target_include_directories(legcal_fw_app PUBLIC include)
target_link_libraries(legcal_fw_app PUBLIC legcal::common legcal::hal legcal_fw_sensing legcal_fw_link legcal_fw_storage legcal_calib_float
                      PRIVATE legcal_embedded_warnings)
