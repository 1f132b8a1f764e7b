# `legcal eval`: the realistic condition (real-body motions and artefacts) and the paper's experiments on the
# simulator, with the report and the plots.
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
add_library(legcal_eval STATIC src/eval.cpp src/realistic.cpp src/realistic_report.cpp src/trust_report.cpp src/report.cpp src/eval_cli.cpp)
# The real recordings (eval --real): datasets readers through libmatio.
target_sources(legcal_eval PRIVATE src/real.cpp src/real_heading.cpp src/real_report.cpp src/real_cli.cpp)
target_sources(legcal_eval PRIVATE src/knee_family.cpp)
target_include_directories(legcal_eval PUBLIC include PRIVATE src)
find_package(Threads REQUIRED)
target_link_libraries(legcal_eval
  PUBLIC legcal_sim legcal_host_calib legcal_host_fusion nlohmann_json::nlohmann_json
  PRIVATE legcal_datasets CLI11::CLI11 Threads::Threads legcal_warnings)
target_compile_definitions(legcal_eval PRIVATE LEGCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
legcal_glue_sources(src/eval_cli.cpp src/real_cli.cpp)  # the eval command
