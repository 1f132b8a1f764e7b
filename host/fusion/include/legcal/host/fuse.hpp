// Runs the hub's orientation filter (common/fusion, float) over a CSV recording on the host.
#pragma once

#include <array>
#include <cstddef>
#include <string>

#include "legcal/fusion/fusion.hpp"
#include "legcal/io/recording.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::host {

enum class FusionMode { k6d, k9d };

struct FuseReport {
  std::array<bool, io::kImuCount> fused{};                ///< IMUs that got S_quat_* columns
  std::array<std::size_t, io::kImuCount> invalid_rows{};  ///< leading rows before the filter reported valid
  std::array<bool, io::kImuCount> any_rest{};             ///< the filter saw rest at least once
  std::array<std::size_t, io::kImuCount> mag_disturbed_rows{};
  std::array<Vec3<float>, io::kImuCount> final_bias_rad_s{};
  double sample_period_s = 0.0;
  FusionMode mode = FusionMode::k9d;
};

/// Adds (or replaces) the quaternion columns of every IMU the recording holds, from its own acc, gyro and, in
/// 9D, mag. Fails without touching rec if 9D is asked for an IMU without mag columns, or if the sampling is not
/// uniform (every step within 50 % of the median: the filter runs at one fixed period).
[[nodiscard]] Expected<FuseReport, std::string> fuse_recording(io::Recording* rec, FusionMode mode,
                                                               const fusion::Params<float>& params);

/// 9D when every IMU the recording holds has mag columns, else 6D.
[[nodiscard]] FusionMode default_mode(const io::Recording& rec);

}  // namespace legcal::host
