// Template definitions of the recording-to-result pipeline. Included only by the per-scalar instantiation
// files, so the heavy common/ templates compile once per scalar, in parallel.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "legcal/host/calibration.hpp"
#include "legcal/host/fuse.hpp"
#include "legcal/host/smoother.hpp"

namespace legcal::host {

template <typename S>
Expected<FrameWindow<S>, std::string> to_frames(const io::Recording& rec) {
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (!rec.has_imu[s]) {
      return make_unexpected(std::string("recording has no IMU ") + io::kImuLetters[s] +
                             " (calibration needs A = pelvis, B = thigh and C = shank)");
    }
  }
  if (rec.size() < 3) {
    return make_unexpected(std::string("recording has fewer than 3 samples"));
  }
  if (const auto checked = check_recording(rec); !checked) {
    return make_unexpected(checked.error());
  }
  std::vector<double> dt(rec.size() - 1);
  for (std::size_t i = 0; i + 1 < rec.size(); ++i) {
    dt[i] = rec.t_s[i + 1] - rec.t_s[i];
  }
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < dt.size(); ++i) {
    if (std::abs(dt[i] - median) > 0.25 * median) {
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "non-uniform sampling: step %.6g s between samples %zu and %zu, median step %.6g s "
                    "(resample the recording first)",
                    dt[i], i + 1, i + 2, median);
      return make_unexpected(std::string(buf));
    }
  }
  FrameWindow<S> w;
  w.rate_hz = static_cast<S>(1.0 / median);
  w.has_orientation = rec.has_quat[0] && rec.has_quat[1] && rec.has_quat[2];
  w.frames.resize(rec.size());
  for (std::size_t i = 0; i < rec.size(); ++i) {
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      const io::ImuRow& row = rec.rows[i][s];
      ImuKin<S>& k = w.frames[i].imu[s];
      k.acc_mps2 = Vec3<double>(row.acc_mps2[0], row.acc_mps2[1], row.acc_mps2[2]).cast<S>();
      k.gyr_rad_s = Vec3<double>(row.gyr_rad_s[0], row.gyr_rad_s[1], row.gyr_rad_s[2]).cast<S>();
      if (w.has_orientation) {
        k.q_gs =
            Quat<double>(row.quat_wxyz[0], row.quat_wxyz[1], row.quat_wxyz[2], row.quat_wxyz[3]).normalized().cast<S>();
      }
    }
  }
  return w;
}

template <typename S>
Expected<PipelineResult<S>, std::string> run_pipeline(const io::Recording& rec, const PipelineOptions<S>& options) {
  const bool all_imus = rec.has_imu == std::array<bool, io::kImuCount>{true, true, true};
  const bool all_quat = rec.has_quat == std::array<bool, io::kImuCount>{true, true, true};
  const bool no_quat = rec.has_quat == std::array<bool, io::kImuCount>{};
  const bool all_mag = rec.has_mag == std::array<bool, io::kImuCount>{true, true, true};
  // 6D smoothing relates the IMUs' headings only through the recording's own orientations.
  const bool smooth =
      all_imus &&
      ((options.orientation == OrientationSource::kSmoothed && (all_mag || all_quat)) ||
       (options.orientation == OrientationSource::kAuto && no_quat && all_mag && options.fuse_missing_orientation));
  io::Recording fused;
  const char* source = all_quat ? "recording" : "none";
  std::array<std::size_t, io::kImuCount> disturbed{};
  if (smooth) {
    fused = rec;
    const auto report = smooth_recording(&fused, params_double(options.fusion));
    if (!report) {
      return make_unexpected("orientation smoothing: " + report.error());
    }
    source = report->mode == FusionMode::k9d ? "smoothed_9d" : "smoothed_6d";
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      disturbed[s] = report->stats[s].mag_disturbed_samples;
    }
  }
  auto window = to_frames<double>(smooth ? fused : rec);
  if (!window) {
    return make_unexpected(window.error());
  }
  PipelineResult<S> out;
  out.input_rate_hz = static_cast<S>(window->rate_hz);
  out.input_frames = window->frames.size();
  out.orientation_fused = smooth;
  out.orientation_source = source;
  out.mag_disturbed_samples = disturbed;
  const double rate_hz = window->rate_hz;
  const calib::PreprocessOptions<double> base{options.preprocess.differentiator,
                                              static_cast<double>(options.preprocess.sg_window_s),
                                              options.preprocess.sg_order, options.preprocess.smooth_signals,
                                              static_cast<double>(options.preprocess.output_rate_hz)};
  out.preprocess = options.preprocess;
  out.preprocessing.window_s = base.sg_window_s;
  out.solver_rate_hz = options.preprocess.output_rate_hz > S(0) ? options.preprocess.output_rate_hz : out.input_rate_hz;
  std::string why;
  // The rate first: below it no window is chosen; the length against the window actually chosen.
  out.window_problem = check_window_for_preprocessing(window->frames.size(), rate_hz, 0.0, options.adapt, &why);
  if (out.window_problem == WindowProblem::kRateTooLow) {
    out.window_problem_message = why;
    out.result.method = options.calib.method;
    return out;
  }
  // The window and time-offset criteria use model (13) on the recorded orientations, so a relative heading the data
  // contradict (6D fusion, a disturbed magnetometer) would spoil them: it is estimated first, on the window
  // preprocessed as given, and turned into A's and C's orientations before the choice (calib/heading.hpp).
  calib::RelativeHeadings<double> pre_heading;
  bool orientation_usable = window->has_orientation;
  const bool heading_first = window->has_orientation && options.calib.heading.mode != calib::HeadingMode::kOff &&
                             (options.adapt.choose_window || options.adapt.estimate_time_offsets);
  if (heading_first) {
    std::vector<KinFrame<double>> given(calib::preprocess_max_output(window->frames.size()));
    const auto n = calib::preprocess<double>(Span<const KinFrame<double>>(window->frames.data(), window->frames.size()),
                                             rate_hz, base, Span<KinFrame<double>>(given));
    if (n) {
      given.resize(*n);
      const calib::HeadingOptions<double> ho{options.calib.heading.mode,
                                             static_cast<double>(options.calib.heading.significance_sigmas),
                                             static_cast<double>(options.calib.heading.min_correction_rad),
                                             static_cast<double>(options.calib.heading.determined_sigma_rad)};
      // Orientations that contradict the gyros are not used by the criteria either (the calibration says so).
      const auto check = calib::check_orientation_against_gyro<double>(
          Span<const KinFrame<double>>(given.data(), given.size()), rate_hz);
      for (const double m : check.mismatch) {
        orientation_usable =
            orientation_usable && m <= static_cast<double>(options.calib.max_orientation_gyro_mismatch);
      }
      pre_heading =
          calib::estimate_relative_headings<double>(Span<const KinFrame<double>>(given.data(), given.size()), ho);
      const Quat<double> qa(
          Eigen::AngleAxis<double>(pre_heading.hip.applied ? pre_heading.hip.psi_rad : 0.0, Vec3<double>::UnitZ()));
      const Quat<double> qc(
          Eigen::AngleAxis<double>(pre_heading.knee.applied ? pre_heading.knee.psi_rad : 0.0, Vec3<double>::UnitZ()));
      if (orientation_usable && (pre_heading.hip.applied || pre_heading.knee.applied)) {
        for (KinFrame<double>& f : window->frames) {
          f[ImuId::kA].q_gs = qa * f[ImuId::kA].q_gs;
          f[ImuId::kC].q_gs = qc * f[ImuId::kC].q_gs;
        }
      }
    }
  }
  const calib::PreprocessOptions<double> chosen =
      adapt_preprocessing(&window->frames, rate_hz, orientation_usable, base, options.adapt, &out.preprocessing);
  out.preprocess.sg_window_s = static_cast<S>(chosen.sg_window_s);
  const auto layout = calib::preprocess_layout(rate_hz, chosen);
  if (!layout) {
    return make_unexpected(std::string("preprocessing: ") + calib::to_string(layout.error()));
  }
  out.window_problem = check_window_for_preprocessing(
      window->frames.size(), rate_hz, 2.0 * static_cast<double>(layout->margin) / rate_hz, options.adapt, &why);
  if (out.window_problem != WindowProblem::kNone) {
    out.window_problem_message = why;
    out.result.method = options.calib.method;
    return out;
  }
  std::vector<KinFrame<S>> in(window->frames.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    for (std::size_t s = 0; s < kImuCount; ++s) {
      const ImuKin<double>& src = window->frames[i].imu[s];
      in[i].imu[s].acc_mps2 = src.acc_mps2.cast<S>();
      in[i].imu[s].gyr_rad_s = src.gyr_rad_s.cast<S>();
      in[i].imu[s].q_gs = src.q_gs.cast<S>();
    }
  }
  std::vector<KinFrame<S>> pre(calib::preprocess_max_output(in.size()));
  const auto count = calib::preprocess<S>(Span<const KinFrame<S>>(in.data(), in.size()), static_cast<S>(rate_hz),
                                          out.preprocess, Span<KinFrame<S>>(pre));
  if (!count) {
    return make_unexpected(std::string("preprocessing: ") + calib::to_string(count.error()));
  }
  pre.resize(*count);
  if (options.adapt.exclude_impacts) {
    // Leave out the frames whose filter window covers an impact sample (weight zero in every method's cost).
    const std::vector<bool> impact =
        detect_impacts(window->frames, rate_hz, options.adapt, &out.preprocessing.impact_jerk_threshold_mps3);
    std::vector<std::size_t> prefix(impact.size() + 1, 0);
    for (std::size_t i = 0; i < impact.size(); ++i) {
      prefix[i + 1] = prefix[i] + (impact[i] ? 1 : 0);
    }
    out.preprocessing.impact_samples = prefix.back();
    const auto m = static_cast<std::size_t>(layout->margin);
    std::size_t kept = 0;
    for (std::size_t j = 0; j < pre.size(); ++j) {
      const std::size_t c = m + j * static_cast<std::size_t>(layout->factor);
      if (prefix[std::min(c + m + 1, impact.size())] - prefix[c - m] == 0) {
        pre[kept++] = pre[j];
      }
    }
    out.preprocessing.excluded_frames = pre.size() - kept;
    out.preprocessing.impacts_excluded = true;
    pre.resize(kept);
  }
  out.result = calib::calibrate<S>(Span<const KinFrame<S>>(pre.data(), pre.size()), out.solver_rate_hz,
                                   window->has_orientation, options.calib);
  // The heading the result reports is the one found on the orientations as given; a further correction the
  // calibration applied on top of the first is added to it.
  auto merge_heading = [](const calib::JointHeading<double>& first, calib::JointHeading<S>* h) {
    if (!first.applied) {
      return;
    }
    const S second = h->applied ? h->psi_rad : S(0);
    const calib::JointHeading<S> kept = *h;
    h->estimated = first.estimated;
    h->applied = true;
    h->determined = first.determined;
    h->significant = first.significant;
    h->psi_rad = calib::detail::wrap_angle(static_cast<S>(first.psi_rad) + second);
    h->cost_given = static_cast<S>(first.cost_given);
    h->sigma_rad = std::max(static_cast<S>(first.sigma_rad), kept.sigma_rad);
  };
  merge_heading(pre_heading.hip, &out.result.heading.hip);
  merge_heading(pre_heading.knee, &out.result.heading.knee);
  out.gate = calib::evaluate_gate<S>(Span<const KinFrame<S>>(pre.data(), pre.size()), out.solver_rate_hz,
                                     window->has_orientation, out.result, options.gate);
  return out;
}

}  // namespace legcal::host
