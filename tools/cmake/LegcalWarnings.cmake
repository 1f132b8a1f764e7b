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
# Eigen objects on the stack, with no heap and no pointer arithmetic of ours, so they keep UndefinedBehaviorSanitizer
# and drop only ASan's instrumentation; every caller around them is still instrumented.
# legcal_heavy_instantiation(<source> ...) applies both this and legcal_no_debug_info.
function(legcal_heavy_instantiation)
  set(opts "$<$<CONFIG:Debug>:-g0>")
  if(LEGCAL_SANITIZE)
    list(APPEND opts "$<$<CONFIG:Debug>:-fno-sanitize=address>")
  endif()
  set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} PROPERTIES COMPILE_OPTIONS "${opts}")
endfunction()
