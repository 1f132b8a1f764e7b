// In-memory form of a CSV recording (README "Recording format"). Host-side only: it owns std::vector storage.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace legcal::io {

inline constexpr std::size_t kImuCount = 3;  // A = pelvis, B = thigh, C = shank
inline constexpr std::array<char, kImuCount> kImuLetters = {'A', 'B', 'C'};

/// One IMU at one sample instant. Units are SI; see the README for sign conventions.
struct ImuRow {
  std::array<double, 3> acc_mps2{};                     ///< specific force, +9.81 m/s^2 up at rest
  std::array<double, 3> gyr_rad_s{};                    ///< angular rate in the IMU frame
  std::array<double, 3> mag_ut{};                       ///< magnetic field, valid only if Recording::has_mag[s]
  std::array<double, 4> quat_wxyz{1.0, 0.0, 0.0, 0.0};  ///< R_GS as unit quaternion, valid if has_quat[s]
};

struct Recording {
  std::vector<double> t_s;                          ///< strictly increasing sample times
  std::vector<std::array<ImuRow, kImuCount>> rows;  ///< rows.size() == t_s.size()
  std::array<bool, kImuCount> has_imu{};            ///< acc + gyro columns present for A, B, C
  std::array<bool, kImuCount> has_mag{};
  std::array<bool, kImuCount> has_quat{};
  std::vector<std::string> comments;  ///< '#' lines, without the leading '#', kept for provenance

  [[nodiscard]] std::size_t size() const noexcept { return t_s.size(); }
};

}  // namespace legcal::io
