// The realistic condition of `legcal-lab eval`: what a wearer does when told "move for half a minute", with the
// artefacts of IMUs on a body (soft tissue, heel-strike wobble and impacts, a knee off its hinge, sample-time
// offsets, consumer-MEMS errors) and the orientation sources recordings come with (9D, 6D, a disturbed
// magnetometer); axes estimated. Every window's estimates, 1-sigma, status and truth go into results.json, so that
// coverage and gate tables can be computed from it without re-running.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "legcal/io/recording.hpp"
#include "legcal/sim/body/body_config.hpp"
#include "legcal/sim/presets.hpp"

namespace legcal::eval {

/// What an estimator returns for one window.
struct WindowEstimate {
  std::string status;                ///< the calibration's status ("ok", ...); "error: ..." when the input was refused
  std::array<double, 12> lever_m{};  ///< l_mA, l_mB, l_nB, l_nC stacked (each x, y, z; IMU frames)
  std::array<double, 12> sigma_m{};  ///< reported 1-sigma per component; infinite or NaN = not observable
  double excitation_hip = 0.0;
  double excitation_knee = 0.0;
  int iterations = 0;
  nlohmann::ordered_json details;  ///< anything else worth keeping (method, knee model, preprocessing choices)
};

/// An estimator of the realistic condition: a name (a column of the report) and how it turns a recording into
/// lever arms. Add new pipelines or methods to realistic_estimators().
struct RealisticEstimator {
  std::string name;
  std::function<WindowEstimate(const io::Recording&)> run;
};

/// legcal's calibration as `legcal calibrate --input` runs it (its default preprocessing, axes estimated), with the
/// method forced: seel, relative, coupled and auto (the default).
[[nodiscard]] RealisticEstimator pipeline_estimator(const std::string& method);
[[nodiscard]] std::vector<RealisticEstimator> realistic_estimators();

/// One motion of the condition.
struct RealisticMotion {
  std::string
      name;  ///< report key: walk-0.8, walk-1.2, walk-1.6, run, sit-to-stand, squat, leg-swing, mixed, type1, type2
  sim::Motion motion = sim::Motion::kWalk;
  double speed_mps = 0.0;  ///< walking and running
};
[[nodiscard]] std::vector<RealisticMotion> realistic_motions();

/// Two disjoint seed sets: choose constants on `tune`, report on `report`.
enum class Split : std::uint8_t { kTune, kReport };
[[nodiscard]] const char* to_string(Split s) noexcept;
/// The seed of the k-th body of a motion (shared by its windows and orientation sources: paired comparisons).
[[nodiscard]] std::uint64_t realistic_seed(Split split, std::uint64_t base_seed, std::size_t motion_index,
                                           std::size_t k);

struct RealisticOptions {
  bool quick = false;
  Split split = Split::kReport;
  std::uint64_t seed = 1;  ///< base seed
  int bodies = 3;          ///< seeds per motion: windows = motions x windows x sources x bodies
  std::vector<double> windows_s = {10.0, 20.0, 30.0};
  std::vector<sim::OrientationSource> sources = {sim::OrientationSource::k9d, sim::OrientationSource::k6d,
                                                 sim::OrientationSource::kMagDisturbed};
  std::vector<RealisticMotion> motions = realistic_motions();
  double rate_hz = 100.0;
  unsigned threads = 2;
  std::function<void(std::size_t, std::size_t, const std::string&)> progress;
};

/// --quick: walking, squats and type 1; 10 s windows; 9D and 6D; one body each.
[[nodiscard]] RealisticOptions quick_realistic(RealisticOptions o);

/// The simulator configuration of one window.
[[nodiscard]] sim::SimConfig realistic_window_config(const RealisticMotion& m, double window_s,
                                                     sim::OrientationSource source, std::uint64_t seed, double rate_hz);

/// Runs every window through every estimator: {"meta": ..., "windows": [...]}.
[[nodiscard]] nlohmann::ordered_json run_realistic(const RealisticOptions& options,
                                                   const std::vector<RealisticEstimator>& estimators);

/// The report section (markdown) and its targets, from run_realistic's JSON.
[[nodiscard]] std::string realistic_report_md(const nlohmann::ordered_json& realistic);

}  // namespace legcal::eval
