# libFuzzer targets, one per decoder (clang only: the `fuzz` preset). Each runs for a bounded time through
# tests/fuzz/run_fuzz.sh, registered as a test of the debug build (tests/CMakeLists.txt).
set(LEGCAL_FUZZ_TARGETS fuzz_hid_report fuzz_can_reassembly fuzz_recording_reader fuzz_csv_reader fuzz_local_transport
    fuzz_control_request fuzz_daemon_config fuzz_hub_commands fuzz_hidraw_sysfs fuzz_xio_csv fuzz_qmt_arrays)
add_custom_target(legcal_fuzzers)
foreach(t IN LISTS LEGCAL_FUZZ_TARGETS)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE legcal::common legcal_host_io legcal_warnings)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  add_dependencies(legcal_fuzzers ${t})
endforeach()
# The local transport and the replay window are the hub side's: they need the sim port and the sensing headers.
target_link_libraries(fuzz_local_transport PRIVATE legcal_hal_sim legcal_firmware_sensing)
# The daemon's parsers, compiled here from their sources: linking legcal_daemon_core would build the whole host
# side (solver pipeline, sessions) with the fuzz flags for two small files. The config's types only need headers.
find_package(nlohmann_json REQUIRED)
set(_daemon ${PROJECT_SOURCE_DIR}/host/daemon)
target_sources(fuzz_control_request PRIVATE ${_daemon}/src/request.cpp)
target_include_directories(fuzz_control_request PRIVATE ${_daemon}/include)
target_link_libraries(fuzz_control_request PRIVATE nlohmann_json::nlohmann_json)
target_sources(fuzz_daemon_config PRIVATE ${_daemon}/src/config.cpp ${_daemon}/src/http_listen.cpp)
target_include_directories(fuzz_daemon_config PRIVATE ${_daemon}/include ${PROJECT_SOURCE_DIR}/host/session/include
                           ${PROJECT_SOURCE_DIR}/host/calib/include)
target_link_libraries(fuzz_daemon_config PRIVATE legcal_daemon_client legcal_host_link nlohmann_json::nlohmann_json)
# The hub application with its HID link: firmware::app::Hub pulls in the on-hub recalibration, so calibrate<float> too.
target_link_libraries(fuzz_hub_commands PRIVATE legcal_firmware_app legcal_firmware_link legcal_hal_sim)
# The hidraw bus scan's parsers, from their one source file (legcal_host_link would pull in libusb and hidapi).
target_sources(fuzz_hidraw_sysfs PRIVATE ${PROJECT_SOURCE_DIR}/host/link/src/hidraw_sysfs.cpp)
target_include_directories(fuzz_hidraw_sysfs PRIVATE ${PROJECT_SOURCE_DIR}/host/link/include)
# The qmt reader's own layer (tools/datasets): array checks, leg and span cut, orientation conversion. libmatio,
# which parses the MAT bytes, is not fuzzed here.
target_link_libraries(fuzz_qmt_arrays PRIVATE legcal_datasets)
