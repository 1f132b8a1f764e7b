#include "legcal/host/fuse.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace legcal::host {

FusionMode default_mode(const io::Recording& rec) {
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (rec.has_imu[s] && !rec.has_mag[s]) {
      return FusionMode::k6d;
    }
  }
  return FusionMode::k9d;
}

Expected<FuseReport, std::string> fuse_recording(io::Recording* rec, FusionMode mode,
                                                 const fusion::Params<float>& params) {
  if (rec->size() < 2) {
    return make_unexpected(std::string("recording has fewer than 2 samples"));
  }
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (mode == FusionMode::k9d && rec->has_imu[s] && !rec->has_mag[s]) {
      return make_unexpected(std::string("9D fusion needs magnetometer columns, and IMU ") + io::kImuLetters[s] +
                             " has none (use --mode 6d)");
    }
  }
  std::vector<double> dt(rec->size() - 1);
  for (std::size_t i = 0; i + 1 < rec->size(); ++i) {
    dt[i] = rec->t_s[i + 1] - rec->t_s[i];
  }
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < dt.size(); ++i) {
    if (std::abs(dt[i] - median) > 0.5 * median) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "non-uniform sampling: step %.6g s between samples %zu and %zu, median %.6g s (resample first)",
                    dt[i], i + 1, i + 2, median);
      return make_unexpected(std::string(buf));
    }
  }
  auto made = fusion::OrientationFilter<float>::make(params, static_cast<float>(median));
  if (!made) {
    return make_unexpected(std::string("fusion parameters: ") + fusion::to_string(made.error()));
  }
  FuseReport report;
  report.sample_period_s = median;
  report.mode = mode;
  auto v3 = [](const std::array<double, 3>& a) {
    return Vec3<float>(static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2]));
  };
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (!rec->has_imu[s]) {
      continue;
    }
    fusion::OrientationFilter<float> f = *made;
    bool seen_valid = false;
    for (std::size_t i = 0; i < rec->size(); ++i) {
      io::ImuRow& row = rec->rows[i][s];
      // read_csv guarantees finite values, so update cannot reject a sample here.
      const auto r = mode == FusionMode::k9d ? f.update(v3(row.gyr_rad_s), v3(row.acc_mps2), v3(row.mag_ut))
                                             : f.update(v3(row.gyr_rad_s), v3(row.acc_mps2));
      static_cast<void>(r);
      const Quat<float> q = mode == FusionMode::k9d ? f.quat_9d() : f.quat_6d();
      row.quat_wxyz = {static_cast<double>(q.w()), static_cast<double>(q.x()), static_cast<double>(q.y()),
                       static_cast<double>(q.z())};
      seen_valid = seen_valid || f.valid();
      report.invalid_rows[s] += seen_valid ? 0U : 1U;
      report.any_rest[s] = report.any_rest[s] || f.rest();
      report.mag_disturbed_rows[s] += f.mag_disturbed() ? 1U : 0U;
    }
    rec->has_quat[s] = true;
    report.fused[s] = true;
    report.final_bias_rad_s[s] = f.bias_rad_s();
  }
  return report;
}

}  // namespace legcal::host
