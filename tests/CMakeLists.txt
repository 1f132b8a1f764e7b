find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(unit)
add_subdirectory(firmware)
add_subdirectory(daemon)

# The product CLI (legcal) on recordings the lab tool (legcal-lab) simulates; the lab tool's own commands.
foreach(t IN ITEMS simulate_calibrate bad_input export_import replay_signals fuse_calibrate)
  add_test(NAME cli.${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/${t}.sh $<TARGET_FILE:legcal> $<TARGET_FILE:legcal-lab>)
endforeach()
add_test(NAME cli.eval_quick COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/eval_quick.sh $<TARGET_FILE:legcal-lab>)
set_tests_properties(cli.eval_quick PROPERTIES TIMEOUT 600)
add_test(NAME cli.real_recordings COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/real_recordings.sh $<TARGET_FILE:legcal-lab>
         ${CMAKE_CURRENT_SOURCE_DIR}/data)

# --version of every program: the project's version, from the generated legcal/version.hpp.
set(_legcal_programs legcal legcald legcal-lab legcal-hub-sim legcal_fake_hub legcal-hub-linux legcal_solver_bench
    legcal_proto_bench legcal_daemon_bench legcal_device_bench legcal_drift_bench)
set(_legcal_program_files "")
foreach(p IN LISTS _legcal_programs)
  if(TARGET ${p})
    list(APPEND _legcal_program_files $<TARGET_FILE:${p}>)
  endif()
endforeach()
add_test(NAME cli.version COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/version.sh ${PROJECT_VERSION} ${_legcal_program_files})
add_test(NAME cli.completion COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/completion.sh $<TARGET_FILE:legcal>
         ${PROJECT_SOURCE_DIR}/host/cli/dist/legcal.bash-completion)

# The Cortex-M4F test image (built by the cortex-m4f preset) under QEMU; skipped when that build is absent.
add_test(NAME target.qemu_image COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_target_image.sh)
set_tests_properties(target.qemu_image PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# The test image with the instruction-counting plugin of tools/qemu (twice: the count must repeat exactly), and the
# hub firmware image: on-hub recalibration against the host's golden, and its instruction budget. Both skip (77)
# when the image or qemu-system-arm is absent.
add_test(NAME target.insncount COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/insncount.sh
         $<TARGET_FILE:legcal_insncount>)
set_tests_properties(target.insncount PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
add_test(NAME target.hub_image COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_hub_image.sh $<TARGET_FILE:legcal_insncount>)
set_tests_properties(target.hub_image PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# libFuzzer targets: built in the debug tree (LEGCAL_FUZZ: clang with the sanitizers), each run for a bounded time
# (5 s by default, LEGCAL_FUZZ_SECONDS); elsewhere (release, g++) the same tests report a skip.
if(LEGCAL_FUZZ)
  add_subdirectory(fuzz)
else()
  foreach(t IN ITEMS fuzz_hid_report fuzz_can_reassembly fuzz_recording_reader fuzz_csv_reader fuzz_local_transport
                 fuzz_control_request fuzz_http_action fuzz_daemon_config fuzz_hub_commands fuzz_hidraw_sysfs
                 fuzz_xio_csv fuzz_qmt_arrays)
    add_test(NAME fuzz.${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${t} --bin
                                    ${CMAKE_CURRENT_BINARY_DIR}/fuzz/${t})
    set_tests_properties(fuzz.${t} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
  endforeach()
endif()

# Hardware in the loop: the Linux ports in a QEMU guest booted from Debian's kernel (tests/hil/run.sh).
if(TARGET legcal_hal_linux)
  add_subdirectory(hil)
endif()

# legcald's /metrics over HTTP, scraped while a simulated suit is calibrated.
add_test(NAME cli.daemon_metrics COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/metrics.sh $<TARGET_FILE:legcald>
         $<TARGET_FILE:legcal> $<TARGET_FILE:legcal-hub-sim>)
set_tests_properties(cli.daemon_metrics PROPERTIES TIMEOUT 120)

# The dashboard's HTTP API without a browser: the token, the status JSON, and what the write actions refuse.
add_test(NAME cli.dashboard_api COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/dashboard_api.sh $<TARGET_FILE:legcald>
         $<TARGET_FILE:legcal> $<TARGET_FILE:legcal-hub-sim>)
set_tests_properties(cli.dashboard_api PROPERTIES TIMEOUT 120)

# legcald's dashboard in Debian's chromium, headless (tests/browser/dashboard.py: the DevTools protocol on a pipe):
# the suit appears, the meter moves, a write without the token is refused, a calibration from the page's button
# ends verified. Skipped (77) without chromium unless LEGCAL_REQUIRE_BROWSER=1 (tools/run test sets it and installs
# chromium). The screenshot of the run: dashboard.png in the build directory.
add_test(NAME browser.dashboard COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/browser/dashboard.py $<TARGET_FILE:legcald>
                                        $<TARGET_FILE:legcal-hub-sim> ${CMAKE_BINARY_DIR}/dashboard.png)
set_tests_properties(browser.dashboard PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 120)

# legcald end to end: the daemon, the firmware's sim board (legcal-hub-sim) on the local transport, and the CLI
# (tests/cli/daemon.sh); the fake hub (tools/fakehub) only for the read-back mismatch the firmware cannot produce.
foreach(c IN ITEMS plugin unplug two_suits nack drift config)
  add_test(NAME cli.daemon_${c} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/daemon.sh $<TARGET_FILE:legcald>
           $<TARGET_FILE:legcal> $<TARGET_FILE:legcal-hub-sim> $<TARGET_FILE:legcal_fake_hub> ${c})
  set_tests_properties(cli.daemon_${c} PROPERTIES TIMEOUT 300)
endforeach()

# The link-graph check (tools/cmake/LegcalDependencies.cmake) refuses each planted wrong edge in a scratch project.
add_test(NAME cmake.dependency_check COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cmake/dependency_check.sh ${CMAKE_COMMAND}
         ${PROJECT_SOURCE_DIR})
