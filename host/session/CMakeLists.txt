# Per-device session logic: ingest, time alignment, calibration window, excitation meter, push and read-back,
# history. No I/O of its own besides the state file: the link is given to it.
add_library(legcal_host_session STATIC src/session.cpp src/excitation.cpp src/clock_sync.cpp src/drift_monitor.cpp)
target_include_directories(legcal_host_session PUBLIC include)
target_link_libraries(legcal_host_session PUBLIC legcal_host_link legcal_host_calib legcal_host_io nlohmann_json::nlohmann_json
                      PRIVATE legcal_warnings)
