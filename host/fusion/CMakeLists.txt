# Host side of the orientation filter: the hub's filter (common/fusion) run over a recording on the host. The BROAD
# benchmark's reader (MAT files) is a lab tool's, in tools/datasets.
add_library(legcal_host_fusion STATIC src/fuse.cpp)
target_include_directories(legcal_host_fusion PUBLIC include)
target_link_libraries(legcal_host_fusion PUBLIC legcal::common legcal_host_io PRIVATE legcal_warnings)
