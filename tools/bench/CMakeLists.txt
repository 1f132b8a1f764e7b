# legcal_solver_bench: our streaming Levenberg-Marquardt vs Ceres (DENSE_QR) on the paper's coupled 12-parameter
# problem, 60 s at 100 Hz of simulated consumer-MEMS data. Built only with LEGCAL_BENCH (tools/CMakeLists.txt).
find_package(Ceres REQUIRED)
find_package(benchmark REQUIRED)

add_executable(legcal_solver_bench solver_bench.cpp)
target_link_libraries(legcal_solver_bench
  PRIVATE legcal_host_calib legcal_sim Ceres::ceres benchmark::benchmark legcal::version legcal_warnings)
# Ceres, glog and gflags live under /usr/include, a system directory, so their headers do not trip -Werror; the
# imported targets' include directories are SYSTEM as well should they ever point elsewhere.

# legcal_proto_bench: encode/decode throughput of the wire protocol (common/proto) and the link budget table.
add_executable(legcal_proto_bench proto_bench.cpp)
target_link_libraries(legcal_proto_bench PRIVATE legcal::common benchmark::benchmark legcal::version legcal_warnings)

# legcal_daemon_bench: legcald's ingest rate, CPU with 32 simulated suits at 100 Hz, push latency (tools/run
# bench-daemon). Runs the legcald executable as a child process; the fake hubs live in the benchmark.
find_package(CLI11 REQUIRED)
add_executable(legcal_daemon_bench daemon_bench.cpp)
target_link_libraries(legcal_daemon_bench PRIVATE legcal_daemon_core legcal_fake_hub_lib legcal_sim CLI11::CLI11 legcal::version
                      legcal_warnings)

# legcal_calib_bench: one calibration of a 30 s window at 100 Hz, uncertainty and gate included (run_pipeline).
add_executable(legcal_calib_bench calib_bench.cpp)
target_link_libraries(legcal_calib_bench PRIVATE legcal_host_calib legcal_sim benchmark::benchmark legcal_warnings)

# legcal_device_bench: plug-in calibration accuracy through legcald and legcal-hub-sim processes, per motion,
# seed and hub fusion (tools/run bench-device).
add_executable(legcal_device_bench device_bench.cpp)
target_link_libraries(legcal_device_bench PRIVATE legcal_daemon_client legcal_host_io Eigen3::Eigen CLI11::CLI11 legcal::version legcal_warnings)

# legcal_drift_bench: the drift watch on simulated walking, offline (tools/run bench-drift).
add_executable(legcal_drift_bench drift_bench.cpp)
target_link_libraries(legcal_drift_bench PRIVATE legcal_host_calib legcal_sim CLI11::CLI11 legcal::version legcal_warnings)

# legcal_fusion_gait_bench: relative orientation (pelvis-thigh, thigh-shank) of the hub filter and the host smoother
# on simulated walking and running against the truth.
add_executable(legcal_fusion_gait_bench fusion_gait_bench.cpp)
target_link_libraries(legcal_fusion_gait_bench PRIVATE legcal_host_fusion legcal_sim CLI11::CLI11 legcal_warnings)

# legcal_fusion_bench: the filter's cost per update and the host smoother + solve on a 30 s window (Google Benchmark).
add_executable(legcal_fusion_bench fusion_bench.cpp)
target_link_libraries(legcal_fusion_bench PRIVATE legcal_host_calib legcal_sim benchmark::benchmark legcal_warnings)
