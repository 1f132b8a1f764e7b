# libFuzzer targets, one per decoder, built in the sanitized debug tree (clang, LEGCAL_FUZZ). libFuzzer's coverage
# and UBSan's pointer checks go only where the inputs go: the fuzz targets and "_fuzz" copies of the libraries whose
# parsers they drive (the same sources, include directories and definitions). Everything else they link is the
# debug tree's own (the solver, the hub's storage, the daemon's link types): coverage there would steer nothing, and
# the tests that share those libraries keep running uninstrumented code. Each target runs for a bounded time through
# tests/fuzz/run_fuzz.sh as the test fuzz.<target>.
set(LEGCAL_FUZZ_TARGETS fuzz_hid_report fuzz_can_reassembly fuzz_recording_reader fuzz_csv_reader fuzz_local_transport
    fuzz_control_request fuzz_http_action fuzz_daemon_config fuzz_hub_commands fuzz_hidraw_sysfs fuzz_xio_csv
    fuzz_qmt_arrays)
# The imported targets the copies link, visible here.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
set(LEGCAL_FUZZ_FLAGS -fsanitize=fuzzer-no-link -fsanitize=alignment,null,pointer-overflow,vptr,object-size)

# legcal_fuzz_copy(<library> [<source> ...]): <library>_fuzz, compiled with LEGCAL_FUZZ_FLAGS, without the named
# sources (ones no fuzz target reaches). Its links are the library's, with every library that has a _fuzz copy
# already replaced by the copy, so a fuzz target never links both.
function(legcal_fuzz_copy lib)
  get_target_property(dir ${lib} SOURCE_DIR)
  get_target_property(srcs ${lib} SOURCES)
  set(abs "")
  foreach(s IN LISTS srcs)
    if(s IN_LIST ARGN)
      continue()
    elseif(IS_ABSOLUTE "${s}")
      list(APPEND abs "${s}")
    else()
      list(APPEND abs "${dir}/${s}")
    endif()
  endforeach()
  add_library(${lib}_fuzz STATIC EXCLUDE_FROM_ALL ${abs})
  foreach(p INCLUDE_DIRECTORIES INTERFACE_INCLUDE_DIRECTORIES COMPILE_DEFINITIONS INTERFACE_COMPILE_DEFINITIONS)
    get_target_property(v ${lib} ${p})
    if(v)
      set_property(TARGET ${lib}_fuzz PROPERTY ${p} "${v}")
    endif()
  endforeach()
  get_target_property(links ${lib} LINK_LIBRARIES)
  set(mapped "")
  foreach(l IN LISTS links)
    if(l MATCHES "^::@")
      continue()
    endif()
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" l "${l}")
    if(TARGET ${l})
      get_target_property(aliased ${l} ALIASED_TARGET)
      if(aliased)
        set(l ${aliased})
      endif()
    endif()
    if(TARGET ${l}_fuzz)
      list(APPEND mapped ${l}_fuzz)
    else()
      list(APPEND mapped ${l})
    endif()
  endforeach()
  target_link_libraries(${lib}_fuzz PUBLIC ${mapped})
  target_compile_options(${lib}_fuzz PRIVATE ${LEGCAL_FUZZ_FLAGS})
endfunction()

# In dependency order, so each copy links the copies before it. The dataset readers' copy is the qmt layer only
# (fuzz_qmt_arrays): the import command and the BROAD reader are not fuzzed.
foreach(lib IN ITEMS legcal_host_io legcal_host_fusion legcal_hal_sim legcal_firmware_link legcal_firmware_storage
                     legcal_firmware_app)
  legcal_fuzz_copy(${lib})
endforeach()
legcal_fuzz_copy(legcal_datasets src/import_qmt_command.cpp src/broad.cpp)

add_custom_target(legcal_fuzzers)
foreach(t IN LISTS LEGCAL_FUZZ_TARGETS)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE legcal::common legcal_host_io_fuzz legcal_warnings)
  target_compile_options(${t} PRIVATE ${LEGCAL_FUZZ_FLAGS})
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  add_dependencies(legcal_fuzzers ${t})
  add_test(NAME fuzz.${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${t} --bin $<TARGET_FILE:${t}>)
  set_tests_properties(fuzz.${t} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
endforeach()
# The local transport and the replay window are the hub side's: they need the sim port and the sensing headers.
target_link_libraries(fuzz_local_transport PRIVATE legcal_hal_sim_fuzz legcal_firmware_sensing)
# The daemon's parsers, compiled here from their sources: linking legcal_daemon_core would bring the whole host side
# (solver pipeline, sessions) for two small files. The config's types only need headers.
set(_daemon ${PROJECT_SOURCE_DIR}/host/daemon)
target_sources(fuzz_control_request PRIVATE ${_daemon}/src/request.cpp)
target_include_directories(fuzz_control_request PRIVATE ${_daemon}/include)
target_link_libraries(fuzz_control_request PRIVATE nlohmann_json::nlohmann_json)
target_sources(fuzz_http_action PRIVATE ${_daemon}/src/request.cpp)
target_include_directories(fuzz_http_action PRIVATE ${_daemon}/include)
target_link_libraries(fuzz_http_action PRIVATE nlohmann_json::nlohmann_json)
target_sources(fuzz_daemon_config PRIVATE ${_daemon}/src/config.cpp ${_daemon}/src/http_listen.cpp
                                          ${PROJECT_SOURCE_DIR}/host/session/src/drift_monitor.cpp)
target_include_directories(fuzz_daemon_config PRIVATE ${_daemon}/include ${PROJECT_SOURCE_DIR}/host/session/include
                           ${PROJECT_SOURCE_DIR}/host/calib/include)
target_link_libraries(fuzz_daemon_config PRIVATE legcal_daemon_client legcal_host_link nlohmann_json::nlohmann_json)
# The hub application with its HID link: firmware::app::Hub pulls in the on-hub recalibration, so calibrate<float>
# too (the debug tree's: no fuzz input steers a solve).
target_link_libraries(fuzz_hub_commands PRIVATE legcal_firmware_app_fuzz legcal_firmware_link_fuzz legcal_hal_sim_fuzz)
# The hidraw bus scan's parsers, from their one source file (legcal_host_link would pull in libusb and hidapi).
target_sources(fuzz_hidraw_sysfs PRIVATE ${PROJECT_SOURCE_DIR}/host/link/src/hidraw_sysfs.cpp)
target_include_directories(fuzz_hidraw_sysfs PRIVATE ${PROJECT_SOURCE_DIR}/host/link/include)
# The qmt reader's own layer (tools/datasets): array checks, leg and span cut, orientation conversion. libmatio,
# which parses the MAT bytes, is not fuzzed here.
target_link_libraries(fuzz_qmt_arrays PRIVATE legcal_datasets_fuzz)
