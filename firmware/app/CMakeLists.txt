# The hub application (board-independent): commands, sampling, fusion, streaming, NV, on-hub recalibration.
add_library(legcal_firmware_app STATIC src/hub.cpp src/recal.cpp)
target_include_directories(legcal_firmware_app PUBLIC include)
target_link_libraries(legcal_firmware_app PUBLIC legcal::common legcal::hal legcal_firmware_sensing legcal_firmware_link legcal_firmware_storage legcal_calib_float
                      PRIVATE legcal::version legcal_embedded_warnings)
