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
  auto window = to_frames<S>(smooth ? fused : rec);
  if (!window) {
    return make_unexpected(window.error());
  }
  std::vector<KinFrame<S>> pre(calib::preprocess_max_output(window->frames.size()));
  const auto count = calib::preprocess<S>(Span<const KinFrame<S>>(window->frames.data(), window->frames.size()),
                                          window->rate_hz, options.preprocess, Span<KinFrame<S>>(pre));
  if (!count) {
    return make_unexpected(std::string("preprocessing: ") + calib::to_string(count.error()));
  }
  pre.resize(*count);
  PipelineResult<S> out;
  out.input_rate_hz = window->rate_hz;
  out.solver_rate_hz = options.preprocess.output_rate_hz > S(0) ? options.preprocess.output_rate_hz : window->rate_hz;
  out.input_frames = window->frames.size();
  out.orientation_fused = smooth;
  out.orientation_source = source;
  out.mag_disturbed_samples = disturbed;
  out.result = calib::calibrate<S>(Span<const KinFrame<S>>(pre.data(), pre.size()), out.solver_rate_hz,
                                   window->has_orientation, options.calib);
  return out;
}

}  // namespace legcal::host
