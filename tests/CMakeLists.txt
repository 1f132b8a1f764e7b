find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(unit)
add_subdirectory(firmware)
add_subdirectory(fakehub)
add_subdirectory(daemon)

add_test(NAME cli.simulate_calibrate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/simulate_calibrate.sh $<TARGET_FILE:legcal>)
add_test(NAME cli.bad_input COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_input.sh $<TARGET_FILE:legcal>)
add_test(NAME cli.eval_quick COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/eval_quick.sh $<TARGET_FILE:legcal>)
set_tests_properties(cli.eval_quick PROPERTIES TIMEOUT 600)
add_test(NAME cli.real_recordings COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/real_recordings.sh $<TARGET_FILE:legcal>
         ${CMAKE_CURRENT_SOURCE_DIR}/data)
add_test(NAME cli.export_import COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/export_import.sh $<TARGET_FILE:legcal>)
add_test(NAME cli.replay_signals COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/replay_signals.sh $<TARGET_FILE:legcal>)
add_test(NAME cli.fuse_calibrate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/fuse_calibrate.sh $<TARGET_FILE:legcal>)

# The Cortex-M4F test image (built by the cortex-m4f preset) under QEMU; skipped when that build is absent.
add_test(NAME target.qemu_image COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_target_image.sh)
set_tests_properties(target.qemu_image PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# libFuzzer targets: built by the fuzz preset (clang); the debug build runs each for a bounded time (10 s by
# default, LEGCAL_FUZZ_SECONDS) when build/fuzz has them (LEGCAL_FUZZ_BUILD), else the tests report a skip.
if(LEGCAL_FUZZ)
  add_subdirectory(fuzz)
else()
  foreach(t IN ITEMS fuzz_hid_report fuzz_can_reassembly fuzz_recording_reader fuzz_csv_reader fuzz_local_transport
                 fuzz_control_request fuzz_daemon_config fuzz_hub_commands fuzz_hidraw_sysfs fuzz_xio_csv
                 fuzz_qmt_arrays)
    add_test(NAME fuzz.${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${t})
    set_tests_properties(fuzz.${t} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
  endforeach()
endif()

# Hardware in the loop: the Linux ports in a QEMU guest booted from Debian's kernel (tests/hil/run.sh).
if(TARGET legcal_hal_linux)
  add_subdirectory(hil)
endif()

# legcald end to end: the daemon, the firmware's sim board (legcal-hub-sim) on the local transport, and the CLI
# (tests/cli/daemon.sh); the fake hub (tests/fakehub) only for the read-back mismatch the firmware cannot produce.
foreach(c IN ITEMS plugin unplug two_suits nack drift config)
  add_test(NAME cli.daemon_${c} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/daemon.sh $<TARGET_FILE:legcald>
           $<TARGET_FILE:legcal> $<TARGET_FILE:legcal-hub-sim> $<TARGET_FILE:legcal_fake_hub> ${c})
  set_tests_properties(cli.daemon_${c} PROPERTIES TIMEOUT 300)
endforeach()
