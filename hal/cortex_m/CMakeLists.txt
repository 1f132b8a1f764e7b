# The Cortex-M port: reset and fault handling, semihosting console and exit status, the linker scripts, and a
# RAM-backed NvStorage for boards without a flash driver yet (QEMU's mps2-an386 has no flash controller). An OBJECT
# library: the vector table and reset handler must be linked even though nothing references them by name.
enable_language(ASM)
add_library(legcal_hal_cortex_m OBJECT src/startup.cpp src/semihost.cpp src/console.cpp)
target_include_directories(legcal_hal_cortex_m PUBLIC include)
target_link_libraries(legcal_hal_cortex_m PUBLIC legcal::hal PRIVATE legcal_embedded_warnings)
# Images link with -T<one of ld/*.ld>; those INCLUDE ld/sections.ld from here.
target_link_options(legcal_hal_cortex_m INTERFACE -L${CMAKE_CURRENT_SOURCE_DIR}/ld)
set(LEGCAL_CORTEX_M_LD_DIR ${CMAKE_CURRENT_SOURCE_DIR}/ld CACHE INTERNAL "linker scripts of hal/cortex_m")
