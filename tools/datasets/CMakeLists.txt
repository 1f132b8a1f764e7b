# Readers of the benchmark and real-recording datasets for the lab tool (legcal-lab: eval, bench fusion, import-qmt):
# qmt full-body and BROAD. MAT files go through libmatio: nothing that ships may link this library (the link-graph
# check of tools/cmake/LegcalDependencies.cmake enforces it).
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
find_package(CLI11 REQUIRED)

add_library(legcal_datasets STATIC src/mat_arrays.cpp src/orientation_check.cpp src/qmt.cpp
                                   src/import_qmt_command.cpp src/broad.cpp)
target_include_directories(legcal_datasets PUBLIC include)
target_link_libraries(legcal_datasets PUBLIC legcal::common legcal_host_io legcal_host_fusion PRIVATE PkgConfig::MATIO CLI11::CLI11
                      legcal_warnings)
legcal_glue_sources(src/import_qmt_command.cpp)  # the import-qmt command
