// `legcal-lab eval --real DATA_DIR`: the real recordings as checks without optical truth. Windows of 10, 20 and 30 s
// sliding over each recording, both legs, every method, and what can be checked without a reference: the thigh
// (hip-to-knee distance |l_mB - l_nB|) physically plausible, left and right alike, windows of one leg agreeing
// within their stated uncertainty. With it, the diagnosis of the orientations: do they agree with the gyros, how
// much a per-joint relative heading (a 1-D search) lowers the residual of model (13), and whether the sensors'
// time bases agree.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace legcal::eval {

struct RealOptions {
  std::string data_dir;  ///< the folder holding qmt-full-body/ and xio-lower-body/
  std::string out_dir;
  std::vector<double> window_lengths_s = {10.0, 20.0, 30.0};  ///< each slides by half its length
  std::vector<std::string> methods = {"seel", "relative", "coupled", "auto"};
  /// Savitzky-Golay windows the main orientation source is also calibrated with (0 = the pipeline's default, which
  /// every other source uses): how the smoothing of the regressors moves the thigh.
  std::vector<double> sg_windows_s = {0.0, 0.25, 0.35, 0.5};
  /// The heading and timing analysis runs on these preprocessings (0 = the pipeline's default).
  std::vector<double> analysis_sg_windows_s = {0.0, 0.35};
  unsigned threads = 0;  ///< 0 = one per core, at most 2
  /// Called from worker threads as work completes: (done, total, what).
  std::function<void(std::size_t, std::size_t, const std::string&)> progress;
};

/// `$LEGCAL_DATA` if set, else `../shared/data` beside the source tree.
[[nodiscard]] std::string default_real_data_dir();

/// Runs every check on every recording found; a recording that is absent is reported as skipped (with the reason),
/// never an error. The JSON holds every window's estimate (real_results.json).
[[nodiscard]] nlohmann::ordered_json run_real(const RealOptions& options);

/// Writes real_recordings.md and real_results.json into options.out_dir; an empty string on success.
[[nodiscard]] std::string write_real_report(const nlohmann::ordered_json& results, const RealOptions& options);

/// Lines for the terminal: what was skipped and the headline figures.
[[nodiscard]] std::vector<std::string> real_summary_lines(const nlohmann::ordered_json& results);

/// `legcal-lab eval --real [DATA_DIR] --out DIR`: run_real, the report, the summary lines; the exit status (0, or 2
/// when the output cannot be written). data_dir empty: default_real_data_dir().
[[nodiscard]] int run_real_command(const std::string& data_dir, const std::string& out_dir, unsigned threads);

}  // namespace legcal::eval
