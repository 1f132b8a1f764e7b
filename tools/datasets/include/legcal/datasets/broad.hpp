// BROAD benchmark (Laidig, Caruso, Cereatti, Seel, Data 6(7) 2021, CC BY 4.0): trial loading and its error metric.
// A lab reader (MAT files through libmatio, std::vector storage): `legcal-lab bench fusion` and the tests use it;
// nothing that ships links it.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "legcal/fusion/fusion.hpp"
#include "legcal/host/fuse.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::datasets {

/// One BROAD trial as stored in its MAT file (only what the benchmark needs).
struct BroadTrial {
  std::string name;  ///< file stem, e.g. "01_undisturbed_slow_rotation_A"
  double rate_hz = 0.0;
  std::vector<std::array<double, 3>> gyr_rad_s;
  std::vector<std::array<double, 3>> acc_mps2;
  std::vector<std::array<double, 3>> mag_ut;
  std::vector<std::array<double, 4>> opt_quat_wxyz;  ///< IMU -> ENU from the optical system; NaN where lost
  std::vector<bool> movement;
  [[nodiscard]] std::size_t size() const noexcept { return gyr_rad_s.size(); }
};

[[nodiscard]] Expected<BroadTrial, std::string> read_broad_trial(const std::string& path);

/// MAT files of a BROAD folder, sorted by name; error if the folder is missing or holds none.
[[nodiscard]] Expected<std::vector<std::string>, std::string> list_broad_trials(const std::string& dir);

/// BROAD's errors in degrees: RMSE over samples with movement set and a finite optical reference.
struct OrientationErrors {
  double total_deg = 0.0;
  double heading_deg = 0.0;
  double inclination_deg = 0.0;
  std::size_t samples = 0;
};

/// e = q_est * inv(q_ref) in the global frame; total 2 acos|w|, heading 2 atan|z/w|, inclination
/// 2 acos sqrt(w^2 + z^2). Both sequences are IMU -> ENU, w first.
[[nodiscard]] OrientationErrors broad_errors(const std::vector<std::array<double, 4>>& q_est_wxyz,
                                             const std::vector<std::array<double, 4>>& q_ref_wxyz,
                                             const std::vector<bool>& movement);

/// Runs the float filter over a trial from its first sample; returns one quaternion per sample (w, x, y, z).
[[nodiscard]] std::vector<std::array<double, 4>> run_filter(const BroadTrial& trial,
                                                            const fusion::Params<float>& params, host::FusionMode mode);

}  // namespace legcal::datasets
