# Host side of the orientation filter: BROAD benchmark (MAT files through libmatio) and recording fusion.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

add_library(legcal_host_fusion STATIC src/broad.cpp src/fuse.cpp src/smoother.cpp)
target_include_directories(legcal_host_fusion PUBLIC include)
target_link_libraries(legcal_host_fusion PUBLIC legcal::common legcal_host_io PRIVATE PkgConfig::MATIO legcal_warnings)
