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
