// Preprocessing chosen from the recording instead of fixed constants: the Savitzky-Golay window by the block
// cross-validated prediction error of the raw accelerometers, sample-time offsets between the IMUs by a 1-D search
// on the calibration model's cost, and impact samples detected and left out of the solve. docs/preprocessing.md
// explains the criteria and their figures.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "legcal/calib/preprocess.hpp"
#include "legcal/types.hpp"

namespace legcal::host {

enum class WindowCriterion : std::uint8_t {
  kRawAcc,         ///< held-out prediction of the raw accelerometers by the candidate's filtered kinematics
  kMatchedLowPass  ///< held-out residual of the matched evaluation model (rows of (13) low-passed; adapt.cpp)
};

struct AdaptOptions {
  /// Choose the Savitzky-Golay window from the data (needs orientations: the criterion is model (13)); off: the
  /// PreprocessOptions' window is used as given.
  bool choose_window = true;
  /// Candidate windows in seconds (those a rate cannot realise with a cubic, fewer than 5 taps, are skipped).
  std::vector<double> candidate_windows_s = {0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5};
  /// Contiguous blocks of the cross-validation (two folds: even blocks train, odd test, and back).
  int cv_blocks = 10;
  WindowCriterion criterion = WindowCriterion::kMatchedLowPass;
  /// Low-pass of the matched evaluation model: a Savitzky-Golay smoother of this length on the rows of (13).
  double matched_lowpass_window_s = 0.5;
  /// A candidate replaces the given window only if its score is lower by at least this fraction.
  double min_improvement = 0.05;
  /// The largest squared residuals left out of each candidate's score (impacts, slips): a trimmed mean.
  double cv_trim_fraction = 0.05;
  /// Estimate the sample-time offsets of A and C against B and resample them (needs orientations).
  bool estimate_time_offsets = true;
  double max_time_offset_s = 0.05;  ///< search range +-; a minimum on the bound is reported and not applied
  /// Leave out of the solve the frames whose filter window covers a detected impact (jerk of |acc| above
  /// impact_jerk_sigmas robust standard deviations, and |acc| beyond impact_min_g from 1 g).
  bool exclude_impacts = false;
  double impact_jerk_sigmas = 8.0;
  double impact_min_g = 1.0;
  /// Below this rate the motion band of walking (harmonics to about 10 Hz) and a cubic over the shortest window
  /// cannot both be had: the recording is refused with status rate_too_low.
  double min_rate_hz = 25.0;
  /// A window shorter than this (after the filter edges) gives status too_short: the cross-validation needs blocks
  /// of at least half a second, and the calibration several gait cycles.
  double min_duration_s = 5.0;
};

struct WindowScore {
  double window_s = 0.0;
  double score_mps2_sq = 0.0;  ///< trimmed mean squared held-out residual, hip + knee
  double hip_mps2_sq = 0.0;
  double knee_mps2_sq = 0.0;
};

struct OffsetSearch {
  bool estimated = false;
  bool at_bound = false;   ///< the minimum lay on the search bound: not applied
  double offset_s = 0.0;   ///< applied: the IMU's samples are taken as measured this much later than B's
  double cost_zero = 0.0;  ///< per-row cost of the joint's closed form without the shift
  double cost_best = 0.0;  ///< with the shift
};

struct PreprocessReport {
  std::string window_criterion = "fixed";  ///< "block_cv_raw_acc" when chosen from the data
  std::string window_note;                 ///< why the window was not chosen from the data, if it was not
  double window_s = 0.0;                   ///< the Savitzky-Golay window used
  std::vector<WindowScore> scores;
  OffsetSearch offset_a;  ///< A against B (hip)
  OffsetSearch offset_c;  ///< C against B (knee)
  std::string offset_note;
  bool impacts_excluded = false;
  std::size_t impact_samples = 0;   ///< input samples flagged as impacts
  std::size_t excluded_frames = 0;  ///< solver frames left out because their filter window covers an impact
  double impact_jerk_threshold_mps3 = 0.0;
};

/// Problems of the window itself that the pipeline reports as a status (exit 3), not as malformed input.
enum class WindowProblem : std::uint8_t { kNone, kTooShort, kRateTooLow };

[[nodiscard]] constexpr const char* to_string(WindowProblem p) noexcept {
  switch (p) {
    case WindowProblem::kNone: return "none";
    case WindowProblem::kTooShort: return "too_short";
    case WindowProblem::kRateTooLow: return "rate_too_low";
  }
  return "unknown";
}

/// Checks the length and rate against the preprocessing (the longest filter edge of the window actually used).
[[nodiscard]] WindowProblem check_window_for_preprocessing(std::size_t samples, double rate_hz, double window_s,
                                                           const AdaptOptions& o, std::string* message);

/// Chooses the window and offsets and shifts A and C in place (frames at the input rate, alpha not yet computed).
/// base: the options the other choices start from (differentiator, order, output rate). Returns the options to
/// preprocess with; report says what was chosen and why.
[[nodiscard]] calib::PreprocessOptions<double> adapt_preprocessing(std::vector<KinFrame<double>>* frames,
                                                                   double rate_hz, bool has_orientation,
                                                                   const calib::PreprocessOptions<double>& base,
                                                                   const AdaptOptions& o, PreprocessReport* report);

/// Per input sample: true where an impact was detected (jerk of |acc| of any IMU). Sets the threshold used.
[[nodiscard]] std::vector<bool> detect_impacts(const std::vector<KinFrame<double>>& frames, double rate_hz,
                                               const AdaptOptions& o, double* jerk_threshold_mps3);

/// Shifts one IMU's samples by offset_s (resampled at t + offset_s: acc and gyro linearly, orientation by slerp;
/// edge samples held).
void shift_imu_samples(std::vector<KinFrame<double>>* frames, std::size_t imu, double offset_s, double rate_hz);

}  // namespace legcal::host
