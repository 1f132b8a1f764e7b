# Lever-arm record in NV storage: two A/B slots over hal::NvStorage, safe against a power loss at any point.
add_library(legcal_fw_storage STATIC lever_arm_store.cpp)
target_include_directories(legcal_fw_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(legcal_fw_storage PUBLIC legcal::common legcal::hal PRIVATE legcal_embedded_warnings)
