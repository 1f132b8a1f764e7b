# UBSan's checks on pointers, the ones that instrument every Eigen element access (see CMakeLists.txt).
set(LEGCAL_NO_UBSAN_POINTER_CHECKS -fno-sanitize=alignment,null,pointer-overflow,vptr,object-size)

# Warning sets as interface targets, so each part of the tree opts in by linking, not by copying flags.
add_library(legcal_warnings INTERFACE)
target_compile_options(legcal_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wnon-virtual-dtor -Wold-style-cast
  -Wcast-align -Woverloaded-virtual -Werror)

# common/ and firmware/ run on a single-precision FPU: an accidental double costs a soft-float call there.
add_library(legcal_embedded_warnings INTERFACE)
target_link_libraries(legcal_embedded_warnings INTERFACE legcal_warnings)
target_compile_options(legcal_embedded_warnings INTERFACE -Wdouble-promotion)

# The few translation units that instantiate the whole calibration pipeline (or many solver sizes) dominate the
# debug build: without debug info they compile markedly faster, and their code is debugged through the small tests
# that call them. legcal_no_debug_info(<source> ...) drops -g for those sources in Debug builds only.
function(legcal_no_debug_info)
  set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                              PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Debug>:-g0>")
endfunction()

# The whole-pipeline instantiations (calibrate<float>, the double pipeline) are also where AddressSanitizer costs
# the most compile time in the sanitized debug build (about 40 % of those TUs' time). Their memory is fixed-size
# Eigen objects on the stack, with no heap and no pointer arithmetic of ours, so they keep UndefinedBehaviorSanitizer's
# arithmetic checks and drop ASan's instrumentation and UBSan's pointer checks; every caller around them is still
# instrumented. In the fuzz build they also go without libFuzzer's coverage instrumentation: no fuzz input steers a
# solve, and the instrumentation tripled their compile time there.
# legcal_heavy_instantiation(<source> ...) applies all this and legcal_no_debug_info.
function(legcal_heavy_instantiation)
  set(opts "$<$<CONFIG:Debug>:-g0>")
  if(LEGCAL_SANITIZE)
    list(APPEND opts "$<$<CONFIG:Debug>:-fno-sanitize=address>" ${LEGCAL_NO_UBSAN_POINTER_CHECKS})
  endif()
  if(LEGCAL_FUZZ)
    list(APPEND opts "-fno-sanitize=fuzzer-no-link")
  endif()
  set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} PROPERTIES COMPILE_OPTIONS "${opts}")
endfunction()

# The glue executables (CLI, legcald, the fake hub, the daemon's tests) spend their run time in libraries compiled
# elsewhere, and their own sources are mostly CLI11, nlohmann-json and spdlog templates: in the sanitized debug build
# -O0 compiles them markedly faster than the preset's -O1 and changes no test's outcome.
function(legcal_glue_target target)
  target_compile_options(${target} PRIVATE "$<$<CONFIG:Debug>:-O0>")
endfunction()
