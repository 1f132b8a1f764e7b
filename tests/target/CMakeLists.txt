# Target-side test image of common/ for the Cortex-M4F (QEMU mps2-an386). Built only when cross compiling
# (preset cortex-m4f); run with tests/target/run_qemu.sh BUILD_DIR (or the legcal_target_run target).
# The image prints one line per check, then "legcal-target: N passed, M failed", and exits through semihosting
# (SYS_EXIT_EXTENDED) with status 0 or 1.
enable_language(ASM)

set(LEGCAL_TARGET_WINDOW ${PROJECT_SOURCE_DIR}/tests/data/target_window_20s_50hz.bin)
set(LEGCAL_TARGET_LINKER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)
if(NOT EXISTS ${LEGCAL_TARGET_WINDOW})
  message(FATAL_ERROR "missing ${LEGCAL_TARGET_WINDOW} (see tests/data/README.md and tests/target/make_window.py)")
endif()
configure_file(src/window.S.in ${CMAKE_CURRENT_BINARY_DIR}/window.S @ONLY)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/window.S PROPERTIES OBJECT_DEPENDS ${LEGCAL_TARGET_WINDOW})

add_executable(legcal_target
  src/main.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/window.S)
set_target_properties(legcal_target PROPERTIES
  SUFFIX .elf
  # arm-none-eabi-gcc, not g++: the image must not need libstdc++ / libsupc++ (not installed, and not wanted).
  LINKER_LANGUAGE C
  LINK_DEPENDS "${LEGCAL_TARGET_LINKER_SCRIPT};${LEGCAL_CORTEX_M_LD_DIR}/sections.ld")
target_link_libraries(legcal_target PRIVATE legcal_common legcal_calib_float legcal_hal_cortex_m legcal_embedded_warnings)
# Fixed-size Eigen only: any heap use would assert (in builds with asserts) and the symbol check below fails it in
# every build. MinSizeRel brings NDEBUG, which also turns eigen_assert off.
target_compile_definitions(legcal_target PRIVATE EIGEN_NO_MALLOC $<$<CONFIG:MinSizeRel,Release>:EIGEN_NO_DEBUG>)
target_link_options(legcal_target PRIVATE
  -T${LEGCAL_TARGET_LINKER_SCRIPT}
  -Wl,-Map=$<TARGET_FILE_DIR:legcal_target>/legcal_target.map
  -Wl,--print-memory-usage
  # newlib's assembly objects (memset, sbrk) carry no .note.GNU-stack; meaningless on a Cortex-M.
  $<$<VERSION_GREATER_EQUAL:${CMAKE_C_COMPILER_VERSION},12>:-Wl,--no-warn-execstack>)
target_link_libraries(legcal_target PRIVATE m)

# Post-build: flash / RAM figures, and fail the build if the link pulled in the heap, stdio or exceptions.
find_program(LEGCAL_ARM_NM arm-none-eabi-nm REQUIRED)
find_program(LEGCAL_ARM_SIZE arm-none-eabi-size REQUIRED)
add_custom_command(TARGET legcal_target POST_BUILD
  COMMAND ${CMAKE_COMMAND} -DELF=$<TARGET_FILE:legcal_target> -DNM=${LEGCAL_ARM_NM} -DSIZE=${LEGCAL_ARM_SIZE}
          -P ${PROJECT_SOURCE_DIR}/hal/cortex_m/check_image.cmake
  VERBATIM)

add_custom_target(legcal_target_run
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_qemu.sh ${CMAKE_BINARY_DIR}
  DEPENDS legcal_target
  USES_TERMINAL
  VERBATIM)
