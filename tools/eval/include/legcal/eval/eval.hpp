// `legcal-lab eval`: the paper's simulation experiments (Table 1, Figs. 4-6) reproduced on our simulator, with the
// paper's own pipeline next to legcal's, and the acceptance targets checked against what was measured.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "legcal/sim/simulator.hpp"

namespace CLI {
class App;
}

namespace legcal::eval {

/// How a window is turned into solver input.
///   paper:  the paper's pipeline: five-point difference of the raw gyro for alpha, decimation to 10 Hz.
///   legcal: Savitzky-Golay (cubic, 0.15 s) alpha with matched smoothing, full rate.
enum class Pipeline : std::uint8_t { kPaper, kLegcal };

/// One estimator: a calibration method under a pipeline.
struct Estimator {
  std::string name;    ///< column name in the report, e.g. "seel (paper)"
  std::string method;  ///< calib::Method name: seel, seel-corrected, relative, coupled, auto
  Pipeline pipeline = Pipeline::kPaper;
};

/// The estimators of Fig. 5, in report order; the last one is legcal's best pipeline.
[[nodiscard]] std::vector<Estimator> fig5_estimators();

/// Sensor and orientation errors of the simulated windows.
///   paper:      white noise only (ICM-20948 noise densities) and the true orientations, as in the paper's
///               simulation ("noisy synthetic measurements").
///   mems:       a consumer MEMS IMU in full: white noise, bias, scale error, saturation (sim::consumer_mems), true
///               orientations.
///   mems_drift: mems plus the orientation errors of a fusion filter: 1 degree per minute of tilt drift (random
///               walk) and a 2 degree constant heading offset per IMU (1 sigma).
///   mems_fused: mems with the orientations computed by the hub's own 9D filter (common/fusion) from the
///               simulated gyro, accelerometer and magnetometer: the product's real pipeline.
enum class Condition : std::uint8_t { kPaper, kMems, kMemsDrift, kMemsFused };

[[nodiscard]] const char* to_string(Condition c) noexcept;

/// Error of one estimate against the simulator's truth.
struct Errors {
  /// Main figure: RMS over the four vectors, hip vectors in 3-D, knee vectors perpendicular to the knee axis
  /// (the hinge leaves the along-axis part unobservable, math.md). Metres.
  double rmse_m = 0.0;
  double rmse_3d_m = 0.0;  ///< RMS over the four vectors, all in 3-D, against the truth's hinge convention
  double hip_rmse_m = 0.0;
  double knee_perp_rmse_m = 0.0;
  std::string status;  ///< calibration status ("ok", "no_convergence", ...); "error: ..." for an input problem
  int iterations = 0;
};

/// The truth vectors the errors are measured against.
[[nodiscard]] Errors errors_against_truth(const std::array<std::array<double, 3>, 4>& estimate,
                                          const sim::Truth& truth);

struct Options {
  bool quick = false;        ///< a small subset (tests)
  int configurations = 100;  ///< Fig. 5 IMU-to-body configurations per motion type
  int fig4_mountings = 10;
  int fig6_initials = 100;
  double duration_s = 60.0;  ///< per simulated window, axis-isolation phase included
  double rate_hz = 100.0;
  std::uint64_t seed = 1;  ///< base seed; configuration k of type t uses a seed derived from it
  unsigned threads = 0;    ///< 0 = hardware concurrency
  bool plots = true;       ///< PNGs through gnuplot when it is installed
  std::string out_dir;
  /// Called from worker threads as work completes: (done, total, what).
  std::function<void(std::size_t, std::size_t, const std::string&)> progress;
};

/// Applies --quick: 4 configurations, 3 mountings, 8 initial values, 40 s windows.
[[nodiscard]] Options quick_options(Options o);

/// Runs every experiment; the returned JSON holds every measured number (results.json).
[[nodiscard]] nlohmann::ordered_json run_all(const Options& options);

/// Writes report.md, results.json, the plot data and (if gnuplot is found) the PNGs into options.out_dir.
/// Returns an empty string on success, otherwise what went wrong.
[[nodiscard]] std::string write_report(const nlohmann::ordered_json& results, const Options& options);

void add_eval_command(CLI::App& app);

}  // namespace legcal::eval
