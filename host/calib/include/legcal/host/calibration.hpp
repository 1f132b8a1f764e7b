// Host-side calibration: turns a CSV recording into the common/ pipeline's input, runs it, and reports.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "legcal/calib/calibrate.hpp"
#include "legcal/calib/calibrate_float.hpp"
#include "legcal/calib/gate.hpp"
#include "legcal/calib/preprocess.hpp"
#include "legcal/fusion/fusion.hpp"
#include "legcal/host/adapt.hpp"
#include "legcal/io/recording.hpp"

namespace legcal::host {

template <typename S>
struct FrameWindow {
  std::vector<KinFrame<S>> frames;
  S rate_hz = S(0);
  bool has_orientation = false;
};

/// The longest window the pipeline takes: half an hour, at up to 400 Hz. A longer one is a wrong file or a
/// forgotten recording, not a calibration window.
inline constexpr double kMaxWindow_s = 1800.0;
inline constexpr std::size_t kMaxWindowSamples = 720000;

/// What the pipeline refuses before it filters anything, each with a message naming the IMU, the sample and the
/// fix: a window that is empty or too long, time that does not increase, NaN or Inf, acceleration that is not in
/// m/s^2 (median |acc| below 0.5 g, at rest if the IMU rests, else over the window: in g it is about 1; or above 10 g),
/// rate that looks like deg/s (beyond any MEMS range in rad/s), and saturated samples (three or more at an axis'
/// extreme, that extreme a sensor range or the wire's limit: the range clipped the movement, and a clipped window
/// biases the lever arms).
[[nodiscard]] Expected<void, std::string> check_recording(const io::Recording& rec);

/// check_recording, then checks that A, B and C are all present and the sampling is uniform enough for fixed-step
/// filters (every step within 25 % of the median), then converts to frames (alpha not yet computed).
template <typename S>
[[nodiscard]] Expected<FrameWindow<S>, std::string> to_frames(const io::Recording& rec);

template <typename S>
struct PipelineOptions {
  calib::PreprocessOptions<S> preprocess;
  calib::CalibOptions<S> calib;
  calib::GateOptions<S> gate;  ///< the per-joint verdict (calib/gate.hpp)
  /// A recording without any quaternion columns but with mag for A, B and C gets its orientations from the hub's
  /// 9D filter (common/fusion), so the orientation-based methods can run. 6D is not used: each IMU's heading
  /// would start at its own zero, and relative orientations would be wrong by those offsets.
  bool fuse_missing_orientation = true;
  fusion::Params<float> fusion;
  /// The preprocessing chosen from the recording (host/adapt.hpp); preprocess gives the defaults it starts from.
  AdaptOptions adapt;
};

template <typename S>
struct PipelineResult {
  calib::CalibResult<S> result;
  calib::GateResult<S> gate;  ///< per joint: ok, needs_more_motion, inconsistent or implausible
  S input_rate_hz = S(0);
  S solver_rate_hz = S(0);
  std::size_t input_frames = 0;
  bool orientation_fused = false;          ///< orientations came from fuse_recording, not from the recording
  calib::PreprocessOptions<S> preprocess;  ///< what the window was preprocessed with (after the adaptive choice)
  PreprocessReport preprocessing;          ///< the choices and their criteria
  /// The window cannot be preprocessed as chosen (too short, too slowly sampled): result.status is not ok and
  /// the JSON's status names this instead.
  WindowProblem window_problem = WindowProblem::kNone;
  std::string window_problem_message;
};

/// to_frames + preprocess + calibrate. Errors are input problems; a solved-but-not-ok calibration is a result.
template <typename S>
[[nodiscard]] Expected<PipelineResult<S>, std::string> run_pipeline(const io::Recording& rec,
                                                                    const PipelineOptions<S>& options);

/// The result JSON documented in the README ("legcal calibrate").
[[nodiscard]] nlohmann::ordered_json result_to_json(const PipelineResult<double>& r,
                                                    const PipelineOptions<double>& options);

/// The result JSON's `preprocessing` section.
[[nodiscard]] nlohmann::ordered_json preprocessing_json(const PreprocessReport& r, const AdaptOptions& o);

/// The gate's verdict per joint, one line each ("  hip  ok (worst 2-sigma 6.1 mm)").
[[nodiscard]] std::string gate_summary(const calib::GateResult<double>& gate);

/// Human-readable summary (a few lines).
[[nodiscard]] std::string result_summary(const PipelineResult<double>& r);

/// Parses "x,y,z" into a vector; false on malformed input or a zero vector.
[[nodiscard]] bool parse_axis(const std::string& text, Vec3<double>* out);

}  // namespace legcal::host

// The pipeline is instantiated once per scalar in this library (pipeline_double.cpp, pipeline_float.cpp); other
// translation units link to those instead of compiling the templates again.
namespace legcal {
extern template calib::CalibResult<double> calib::calibrate<double>(FrameView<double>, double, bool,
                                                                    const calib::CalibOptions<double>&) noexcept;
extern template Expected<std::size_t, calib::PreprocessError> calib::preprocess<double>(
    Span<const KinFrame<double>>, double, const calib::PreprocessOptions<double>&, Span<KinFrame<double>>) noexcept;
extern template Expected<std::size_t, calib::PreprocessError> calib::preprocess<float>(
    Span<const KinFrame<float>>, float, const calib::PreprocessOptions<float>&, Span<KinFrame<float>>) noexcept;
}  // namespace legcal
