// Window orientation smoother: the hub's filter (common/fusion) run forward, backward and forward again in double
// over a window's raw gyro, accelerometer and (optionally) magnetometer. Each pass starts from the state the
// previous one ended in (the bias, the inclination, the heading and the field reference carried over, the bias
// negated for the reversed time), so every sample sees a settled filter; the output is the mean of the last
// backward and the last forward pass, whose errors have opposite lags.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "legcal/fusion/fusion.hpp"
#include "legcal/host/fuse.hpp"
#include "legcal/io/recording.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::host {

struct SmootherStats {
  Vec3<double> bias_rad_s = Vec3<double>::Zero();  ///< the final forward pass' bias estimate
  std::size_t rest_samples = 0;                    ///< samples the last forward pass saw as rest
  std::size_t mag_disturbed_samples = 0;           ///< ... as magnetically disturbed (9D)
  std::size_t mag_samples = 0;                     ///< samples with a non-zero field (9D)
};

/// One IMU's orientations (sensor -> global, w x y z) at the sample instants. mag empty, or every field zero: 6D,
/// heading relative to the window's start. Sizes of gyr and acc must agree (and of mag unless empty).
[[nodiscard]] std::vector<Quat<double>> smooth_imu(const std::vector<Vec3<double>>& gyr_rad_s,
                                                   const std::vector<Vec3<double>>& acc_mps2,
                                                   const std::vector<Vec3<double>>& mag_ut, double sample_period_s,
                                                   const fusion::Params<double>& params, SmootherStats* stats);

/// The hub's parameters in double.
[[nodiscard]] fusion::Params<double> params_double(const fusion::Params<float>& p);

struct SmoothReport {
  FusionMode mode = FusionMode::k9d;
  /// 6D only: the recording's own orientations set each IMU's heading (the smoothed heading rotated onto theirs by
  /// the window's mean offset), so relative headings are those of the recording and the rest is smoothed.
  bool heading_from_recording = false;
  std::array<SmootherStats, io::kImuCount> stats{};
  double sample_period_s = 0.0;
};

/// Replaces (or adds) the quaternion columns of A, B and C with smoothed ones. 9D when each IMU has mag columns
/// with a non-zero field, else 6D. Fails without touching rec on fewer than 3 samples or non-uniform sampling.
[[nodiscard]] Expected<SmoothReport, std::string> smooth_recording(io::Recording* rec,
                                                                   const fusion::Params<double>& params);

}  // namespace legcal::host
