# common/: header-only math shared by the firmware and the host. It may depend on the standard library and Eigen
# only; nothing here allocates, throws or uses RTTI or iostreams.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(legcal_common INTERFACE)
add_library(legcal::common ALIAS legcal_common)
target_include_directories(legcal_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(legcal_common INTERFACE Eigen3::Eigen)
# EIGEN_MPL2_ONLY keeps LGPL parts out; EIGEN_NO_IO keeps <iostream> out of every translation unit that uses common/.
target_compile_definitions(legcal_common INTERFACE EIGEN_MPL2_ONLY EIGEN_NO_IO)
target_compile_features(legcal_common INTERFACE cxx_std_17)

# Every header must compile on its own, with the embedded warning set (float-clean, -Wconversion, -Werror).
file(GLOB_RECURSE LEGCAL_COMMON_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp)
set(_selfcontained_sources "")
foreach(header IN LISTS LEGCAL_COMMON_HEADERS)
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR}/include ${header})
  string(MAKE_C_IDENTIFIER ${rel} id)
  set(src ${CMAKE_CURRENT_BINARY_DIR}/selfcontained/${id}.cpp)
  file(CONFIGURE OUTPUT ${src} CONTENT "#include \"${rel}\"\n#include \"${rel}\"\n")
  list(APPEND _selfcontained_sources ${src})
endforeach()
# Template bodies are only checked where instantiated: selfcheck/ instantiates the protocol codecs.
list(APPEND _selfcontained_sources ${CMAKE_CURRENT_SOURCE_DIR}/selfcheck/proto_codecs.cpp)
add_library(legcal_common_selfcontained OBJECT ${_selfcontained_sources})
target_link_libraries(legcal_common_selfcontained PRIVATE legcal_common legcal_embedded_warnings)
set_target_properties(legcal_common_selfcontained PROPERTIES EXCLUDE_FROM_ALL $<NOT:$<BOOL:${CMAKE_CROSSCOMPILING}>>)

# The hub's solver, compiled once for whoever links it (firmware, host float pipeline, tests): see
# legcal/calib/calibrate_float.hpp. EIGEN_NO_MALLOC makes any heap use inside it an assertion in builds with asserts.
add_library(legcal_calib_float STATIC instances/calibrate_float.cpp)
# libm after the archive, so the cross link resolves log1pf and friends (the image links with -lm once, early).
target_link_libraries(legcal_calib_float PUBLIC legcal_common m PRIVATE legcal_embedded_warnings)
target_compile_definitions(legcal_calib_float PRIVATE EIGEN_NO_MALLOC)
legcal_heavy_instantiation(instances/calibrate_float.cpp)
