#include "legcal/host/smoother.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace legcal::host {

namespace {

using Filter = fusion::OrientationFilter<double>;

/// The state a pass ends in, as the start of the next pass in the other direction of time: the orientation at the
/// last instant becomes the strapdown start (tilt correction folded in), gravity is taken as settled along +z of
/// the inertial frame, the bias is negated (a reversed clock sees the rate, and its bias, negated), and the field
/// reference and heading carry over. Rest detection and the interval's previous rate start afresh.
fusion::State<double> turned_around(const fusion::State<double>& end) {
  fusion::State<double> s;
  s.q_is = (end.q_ei * end.q_is).normalized();
  s.q_ei = Quat<double>::Identity();
  s.heading_rad = end.heading_rad;
  const Mat3<double> r = s.q_is.toRotationMatrix();
  s.acc_i_lp = Vec3<double>(0.0, 0.0, std::max(end.acc_i_lp.norm(), 1.0));
  s.r_is_lp = r;
  s.bias_rad_s = -end.bias_rad_s;
  s.rb_i_lp = r * s.bias_rad_s;
  s.acc_count = 1U << 30U;  // past every start-up mean
  s.bias_p = end.bias_p;
  s.motion_acc_dev2 = end.motion_acc_dev2;
  s.motion_gyr2 = end.motion_gyr2;
  s.mag_norm_lp_ut = end.mag_norm_lp_ut;
  s.mag_dip_lp_rad = end.mag_dip_lp_rad;
  s.mag_ref_norm_ut = end.mag_ref_norm_ut;
  s.mag_ref_dip_rad = end.mag_ref_dip_rad;
  s.mag_cand_norm_ut = end.mag_cand_norm_ut;
  s.mag_cand_dip_rad = end.mag_cand_dip_rad;
  s.mag_cand_time_s = end.mag_cand_time_s;
  s.mag_undisturbed_s = end.mag_undisturbed_s;
  s.mag_rejection_s = end.mag_rejection_s;
  s.mag_count = end.mag_count;
  s.mag_ref_valid = end.mag_ref_valid;
  s.mag_tilt_settled = end.mag_tilt_settled;
  s.mag_new_accepted = end.mag_new_accepted;
  s.mag_disturbed = end.mag_disturbed;
  s.elapsed_s = end.elapsed_s;
  return s;
}

struct Pass {
  std::vector<Quat<double>> q;
  fusion::State<double> end;
  std::size_t rest = 0;
  std::size_t disturbed = 0;
};

Pass run_pass(Filter f, const std::vector<Vec3<double>>& gyr, const std::vector<Vec3<double>>& acc,
              const std::vector<Vec3<double>>& mag, bool nine_d, bool backward) {
  const std::size_t n = gyr.size();
  Pass p;
  p.q.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = backward ? n - 1 - k : k;
    const Vec3<double> w = backward ? Vec3<double>(-gyr[i]) : gyr[i];
    const auto r = nine_d ? f.update(w, acc[i], mag[i]) : f.update(w, acc[i]);
    static_cast<void>(r);  // a non-finite sample is skipped and keeps the previous orientation
    p.q[i] = nine_d ? f.quat_9d() : f.quat_6d();
    p.rest += f.rest() ? 1U : 0U;
    p.disturbed += f.mag_disturbed() ? 1U : 0U;
  }
  p.end = f.state();
  return p;
}

}  // namespace

fusion::Params<double> params_double(const fusion::Params<float>& p) {
  fusion::Params<double> d;
  d.tau_acc_s = p.tau_acc_s;
  d.tau_mag_s = p.tau_mag_s;
  d.acc_startup_s = p.acc_startup_s;
  d.motion_bias_estimation = p.motion_bias_estimation;
  d.rest_bias_estimation = p.rest_bias_estimation;
  d.mag_disturbance_rejection = p.mag_disturbance_rejection;
  d.bias_sigma_init_deg_s = p.bias_sigma_init_deg_s;
  d.bias_forgetting_time_s = p.bias_forgetting_time_s;
  d.bias_vertical_forgetting = p.bias_vertical_forgetting;
  d.bias_sigma_motion_deg_s = p.bias_sigma_motion_deg_s;
  d.bias_sigma_rest_deg_s = p.bias_sigma_rest_deg_s;
  d.bias_clip_deg_s = p.bias_clip_deg_s;
  d.bias_motion_acc_th_mps2 = p.bias_motion_acc_th_mps2;
  d.bias_motion_gyr_th_deg_s = p.bias_motion_gyr_th_deg_s;
  d.rest_filter_tau_s = p.rest_filter_tau_s;
  d.rest_th_gyr_deg_s = p.rest_th_gyr_deg_s;
  d.rest_th_acc_mps2 = p.rest_th_acc_mps2;
  d.rest_min_time_s = p.rest_min_time_s;
  d.mag_filter_tau_s = p.mag_filter_tau_s;
  d.mag_norm_th = p.mag_norm_th;
  d.mag_dip_th_deg = p.mag_dip_th_deg;
  d.mag_min_undisturbed_s = p.mag_min_undisturbed_s;
  d.mag_new_time_s = p.mag_new_time_s;
  d.mag_new_first_time_s = p.mag_new_first_time_s;
  d.mag_new_min_gyr_deg_s = p.mag_new_min_gyr_deg_s;
  d.mag_max_rejection_s = p.mag_max_rejection_s;
  d.mag_rejection_factor = p.mag_rejection_factor;
  d.mag_ref_tau_s = p.mag_ref_tau_s;
  d.valid_after_s = p.valid_after_s;
  return d;
}

std::vector<Quat<double>> smooth_imu(const std::vector<Vec3<double>>& gyr_rad_s,
                                     const std::vector<Vec3<double>>& acc_mps2, const std::vector<Vec3<double>>& mag_ut,
                                     double sample_period_s, const fusion::Params<double>& params,
                                     SmootherStats* stats) {
  const std::size_t n = gyr_rad_s.size();
  std::vector<Quat<double>> out(n, Quat<double>::Identity());
  auto made = Filter::make(params, sample_period_s);
  if (!made || acc_mps2.size() != n || (!mag_ut.empty() && mag_ut.size() != n) || n == 0) {
    return out;
  }
  std::size_t mag_samples = 0;
  for (const Vec3<double>& m : mag_ut) {
    mag_samples += m.squaredNorm() > 0.0 ? 1U : 0U;
  }
  const bool nine_d = mag_samples > 0;
  Filter f = *made;
  const Pass first = run_pass(f, gyr_rad_s, acc_mps2, mag_ut, nine_d, false);
  f.set_state(turned_around(first.end));
  const Pass back = run_pass(f, gyr_rad_s, acc_mps2, mag_ut, nine_d, true);
  f.set_state(turned_around(back.end));
  const Pass fwd = run_pass(f, gyr_rad_s, acc_mps2, mag_ut, nine_d, false);
  for (std::size_t i = 0; i < n; ++i) {
    const Quat<double>& a = fwd.q[i];
    Quat<double> b = back.q[i];
    if (a.dot(b) < 0.0) {
      b.coeffs() = -b.coeffs();
    }
    out[i] = Quat<double>(a.coeffs() + b.coeffs()).normalized();
  }
  if (stats != nullptr) {
    stats->bias_rad_s = fwd.end.bias_rad_s;
    stats->rest_samples = fwd.rest;
    stats->mag_disturbed_samples = nine_d ? fwd.disturbed : 0U;
    stats->mag_samples = mag_samples;
  }
  return out;
}

Expected<SmoothReport, std::string> smooth_recording(io::Recording* rec, const fusion::Params<double>& params) {
  const std::size_t n = rec->size();
  if (n < 3) {
    return make_unexpected(std::string("recording has fewer than 3 samples"));
  }
  std::vector<double> dt(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    dt[i] = rec->t_s[i + 1] - rec->t_s[i];
  }
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < dt.size(); ++i) {
    if (!(std::abs(dt[i] - median) <= 0.5 * median)) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "non-uniform sampling: step %.6g s between samples %zu and %zu, median %.6g s (resample first)",
                    dt[i], i + 1, i + 2, median);
      return make_unexpected(std::string(buf));
    }
  }
  SmoothReport report;
  report.sample_period_s = median;
  bool all_mag = true;
  std::array<std::vector<Vec3<double>>, io::kImuCount> gyr;
  std::array<std::vector<Vec3<double>>, io::kImuCount> acc;
  std::array<std::vector<Vec3<double>>, io::kImuCount> mag;
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (!rec->has_imu[s]) {
      return make_unexpected(std::string("recording has no IMU ") + io::kImuLetters[s]);
    }
    gyr[s].resize(n);
    acc[s].resize(n);
    bool any_field = false;
    for (std::size_t i = 0; i < n; ++i) {
      const io::ImuRow& r = rec->rows[i][s];
      gyr[s][i] = Vec3<double>(r.gyr_rad_s[0], r.gyr_rad_s[1], r.gyr_rad_s[2]);
      acc[s][i] = Vec3<double>(r.acc_mps2[0], r.acc_mps2[1], r.acc_mps2[2]);
      any_field = any_field || r.mag_ut[0] != 0.0 || r.mag_ut[1] != 0.0 || r.mag_ut[2] != 0.0;
    }
    all_mag = all_mag && rec->has_mag[s] && any_field;
  }
  report.mode = all_mag ? FusionMode::k9d : FusionMode::k6d;
  const bool align_heading = report.mode == FusionMode::k6d && rec->has_quat[0] && rec->has_quat[1] && rec->has_quat[2];
  report.heading_from_recording = align_heading;
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (all_mag) {
      mag[s].resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        const io::ImuRow& r = rec->rows[i][s];
        mag[s][i] = Vec3<double>(r.mag_ut[0], r.mag_ut[1], r.mag_ut[2]);
      }
    }
    std::vector<Quat<double>> q = smooth_imu(gyr[s], acc[s], mag[s], median, params, &report.stats[s]);
    if (align_heading) {
      // Mean heading offset of the recording's orientation from the smoothed one (a rotation about global z).
      double c = 0.0;
      double sn = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        const io::ImuRow& r = rec->rows[i][s];
        const Quat<double> qr =
            Quat<double>(r.quat_wxyz[0], r.quat_wxyz[1], r.quat_wxyz[2], r.quat_wxyz[3]).normalized();
        const Quat<double> d = qr * q[i].conjugate();
        const double yaw = 2.0 * std::atan2(d.z(), d.w());
        c += std::cos(yaw);
        sn += std::sin(yaw);
      }
      const double h = 0.5 * std::atan2(sn, c);  // half the mean yaw: the quaternion's angle
      const Quat<double> rz(std::cos(h), 0.0, 0.0, std::sin(h));
      for (Quat<double>& qi : q) {
        qi = (rz * qi).normalized();
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      io::ImuRow& r = rec->rows[i][s];
      r.quat_wxyz = {q[i].w(), q[i].x(), q[i].y(), q[i].z()};
    }
    rec->has_quat[s] = true;
  }
  return report;
}

}  // namespace legcal::host
