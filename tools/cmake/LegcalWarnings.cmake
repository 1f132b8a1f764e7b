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
# instrumented. libFuzzer's coverage never reaches them (tests/fuzz instruments only the parsers' libraries).
# legcal_heavy_instantiation(<source> ...) applies all this and legcal_no_debug_info.
function(legcal_heavy_instantiation)
  set(opts "$<$<CONFIG:Debug>:-g0>")
  if(LEGCAL_SANITIZE)
    list(APPEND opts "$<$<CONFIG:Debug>:-fno-sanitize=address>" ${LEGCAL_NO_UBSAN_POINTER_CHECKS})
  endif()
  set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} PROPERTIES COMPILE_OPTIONS "${opts}")
endfunction()

# The glue executables (CLI, legcald, the fake hub, the daemon's tests) spend their run time in libraries compiled
# elsewhere, and their own sources are mostly CLI11, nlohmann-json and spdlog templates: in the sanitized debug build
# -O0 compiles them markedly faster than the preset's -O1 and changes no test's outcome.
function(legcal_glue_target target)
  target_compile_options(${target} PRIVATE "$<$<CONFIG:Debug>:-O0>")
endfunction()

# The same for single sources whose job is a command line (CLI11 option registration and parsing, a command's
# body calling into libraries): CLI11 is header-only, and its inline code costs most of such a file's compile time
# at -O1 with the sanitizers (a file holding one option and a parse: 10.5 s of CPU at -O1, 3.2 s at -O0).
# legcal_glue_sources(<source> ...), in the directory that adds the sources.
function(legcal_glue_sources)
  set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                              PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Debug>:-O0>")
endfunction()
