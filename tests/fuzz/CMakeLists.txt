# libFuzzer targets, one per decoder (clang only: the `fuzz` preset). Each runs for a bounded time through
# tests/fuzz/run_fuzz.sh, registered as a test of the debug build (tests/CMakeLists.txt).
set(LEGCAL_FUZZ_TARGETS fuzz_hid_report fuzz_can_reassembly fuzz_recording_reader fuzz_csv_reader fuzz_local_transport)
add_custom_target(legcal_fuzzers)
foreach(t IN LISTS LEGCAL_FUZZ_TARGETS)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE legcal::common legcal_host_io legcal_warnings)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  add_dependencies(legcal_fuzzers ${t})
endforeach()
# The local transport and the replay window are the hub side's: they need the sim port and the sensing headers.
target_link_libraries(fuzz_local_transport PRIVATE legcal_hal_sim legcal_fw_sensing)
