# Per-device session logic: ingest, time alignment, calibration window, excitation meter, push and read-back,
# history. No I/O of its own besides the state file: the link is given to it. One job a file: session.cpp keeps the
# orchestration; command_channel (queue, retries), ingest (sequence gaps), window (assembly and meter), history
# (state file), pipeline_solver (the worker thread), record and status_json (the record and the JSON forms).
add_library(legcal_host_session STATIC
  src/session.cpp src/command_channel.cpp src/ingest.cpp src/window.cpp src/history.cpp src/pipeline_solver.cpp
  src/record.cpp src/status_json.cpp src/excitation.cpp src/clock_sync.cpp src/drift_monitor.cpp)
target_include_directories(legcal_host_session PUBLIC include)
target_link_libraries(legcal_host_session PUBLIC legcal_host_link legcal_host_calib legcal_host_io nlohmann_json::nlohmann_json
                      PRIVATE legcal_warnings)
