#include "legcal/session/window.hpp"

#include <cmath>

#include "legcal/io/hex.hpp"

namespace legcal::session {

bool sample_rows(const proto::SampleFrame& s, const proto::DeviceInfo& info, bool needs_hub_quat, ImuRows* rows) {
  bool usable = true;
  for (std::size_t i = 0; i < proto::kImuCount; ++i) {
    const proto::ImuSample& m = s.imu[i];
    const std::uint8_t caps = info.imu_caps[i];
    // The hub's quaternions matter only when the pipeline uses them: with the smoother, a sample whose filter is
    // not (yet, or after a restart) valid is still a good raw sample.
    usable = usable && (m.flags & proto::kImuPresent) != 0 &&
             (!needs_hub_quat || (caps & proto::kCapQuat) == 0 || (m.flags & proto::kImuFusionValid) != 0);
    io::ImuRow& r = (*rows)[i];
    for (std::size_t k = 0; k < 3; ++k) {
      r.acc_mps2[k] = m.acc_mps2[k];
      r.gyr_rad_s[k] = m.gyr_rad_s[k];
      r.mag_ut[k] = m.mag_ut[k];
    }
    const double qn = std::sqrt(double(m.quat_wxyz[0]) * m.quat_wxyz[0] + double(m.quat_wxyz[1]) * m.quat_wxyz[1] +
                                double(m.quat_wxyz[2]) * m.quat_wxyz[2] + double(m.quat_wxyz[3]) * m.quat_wxyz[3]);
    for (std::size_t k = 0; k < 4; ++k) {
      // Q14 rounding leaves |q| a little off 1; the CSV contract wants unit quaternions.
      r.quat_wxyz[k] = qn > 0.5 ? m.quat_wxyz[k] / qn : (k == 0 ? 1.0 : 0.0);
    }
  }
  return usable;
}

WindowAssembler::WindowAssembler(double excitation_target, double max_2sigma_m, std::uint32_t max_interpolated_gap)
    : max_interpolated_gap_(max_interpolated_gap), meter_(excitation_target, max_2sigma_m) {}

void WindowAssembler::restart(const std::optional<proto::DeviceInfo>& info, std::uint64_t serial,
                              const std::string& why) {
  if (!window_.t_s.empty()) {
    ++restarts_;
    last_restart_reason_ = why;
  }
  window_ = io::Recording{};
  for (std::size_t i = 0; i < io::kImuCount && info; ++i) {
    window_.has_imu[i] = info->imu_chip[i] != proto::ImuChip::kNone;
    window_.has_mag[i] = (info->imu_caps[i] & proto::kCapMag) != 0;
    window_.has_quat[i] = (info->imu_caps[i] & proto::kCapQuat) != 0;
  }
  window_.comments.push_back(" legcald window of device " + io::serial_text(serial));
  meter_.reset();
  excitation_ = ExcitationReport{};
  excitation_.available = window_.has_quat[0] && window_.has_quat[1] && window_.has_quat[2];
  meter_next_ts_us_ = 0;
}

void WindowAssembler::append(double t_s, const ImuRows& rows) {
  window_.t_s.push_back(t_s);
  window_.rows.push_back(rows);
  last_rows_ = rows;
  if (window_.has_quat[0] && window_.has_quat[1] && window_.has_quat[2]) {
    meter_.add(t_s, rows);
  }
}

WindowAssembler::Added WindowAssembler::add(std::uint64_t timestamp_us, const ImuRows& rows, double rate_hz) {
  Added added;
  if (window_.t_s.empty()) {
    start_ts_us_ = timestamp_us;
    append(0.0, rows);
    return added;
  }
  const double t_s = static_cast<double>(timestamp_us - start_ts_us_) * 1e-6;
  const double last_t = window_.t_s.back();
  const long steps = std::lround((t_s - last_t) * rate_hz);
  if (steps <= 0) {
    added.kind = Added::Kind::kNotAfter;
    return added;
  }
  const auto missing = static_cast<std::uint32_t>(steps - 1);
  added.missing = missing;
  if (missing > max_interpolated_gap_) {
    added.kind = Added::Kind::kGapTooLong;
    return added;
  }
  added.kind = Added::Kind::kAppended;
  // A short gap: linear interpolation (normalised for the quaternion) keeps the sampling uniform, which the
  // fixed-step filters of the pipeline need. Every filled-in sample lies on the line between the two real ones.
  const ImuRows from = last_rows_;
  for (std::uint32_t k = 1; k <= missing; ++k) {
    const double f = static_cast<double>(k) / static_cast<double>(missing + 1);
    ImuRows mid{};
    for (std::size_t i = 0; i < io::kImuCount; ++i) {
      const io::ImuRow& a = from[i];
      const io::ImuRow& b = rows[i];
      double dot = 0.0;
      for (std::size_t c = 0; c < 4; ++c) {
        dot += a.quat_wxyz[c] * b.quat_wxyz[c];
      }
      const double sign = dot < 0.0 ? -1.0 : 1.0;
      double n = 0.0;
      for (std::size_t c = 0; c < 3; ++c) {
        mid[i].acc_mps2[c] = a.acc_mps2[c] + f * (b.acc_mps2[c] - a.acc_mps2[c]);
        mid[i].gyr_rad_s[c] = a.gyr_rad_s[c] + f * (b.gyr_rad_s[c] - a.gyr_rad_s[c]);
        mid[i].mag_ut[c] = a.mag_ut[c] + f * (b.mag_ut[c] - a.mag_ut[c]);
      }
      for (std::size_t c = 0; c < 4; ++c) {
        mid[i].quat_wxyz[c] = a.quat_wxyz[c] + f * (sign * b.quat_wxyz[c] - a.quat_wxyz[c]);
        n += mid[i].quat_wxyz[c] * mid[i].quat_wxyz[c];
      }
      for (std::size_t c = 0; c < 4; ++c) {
        mid[i].quat_wxyz[c] /= std::sqrt(n);
      }
    }
    append(last_t + static_cast<double>(k) / rate_hz, mid);
    ++interpolated_;
  }
  append(last_t + static_cast<double>(missing + 1) / rate_hz, rows);

  // The meter is evaluated ten times a second of hub time, not per sample (a few 6x6 eigen-solves).
  if (timestamp_us >= meter_next_ts_us_) {
    meter_next_ts_us_ = timestamp_us + 100000;
    if (excitation_.available || meter_.samples() > 0) {
      excitation_ = meter_.evaluate();
    }
    added.meter_updated = true;
  }
  return added;
}

const ExcitationReport& WindowAssembler::final_excitation() {
  if (excitation_.available && meter_.samples() > 0) {
    excitation_ = meter_.evaluate();
  }
  return excitation_;
}

io::Recording WindowAssembler::take() {
  io::Recording r = std::move(window_);
  window_ = io::Recording{};
  return r;
}

}  // namespace legcal::session
