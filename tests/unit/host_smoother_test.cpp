// Window smoother (host/fusion): orientations from raw gyro, acc and mag of a window, against a known motion.
// Truth integrated here in double: the rate of sample k is held over the interval before t_k (the filter's
// convention), acc and field are those at t_k.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/fusion/fusion.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/host/smoother.hpp"

namespace legcal {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;
constexpr double kRate = 100.0;

double angle_deg(const Quat<double>& a, const Quat<double>& b) {
  const double w = std::abs((a * b.conjugate()).w());
  return 2.0 * std::acos(std::min(w, 1.0)) * kDeg;
}

struct Window {
  std::vector<Vec3<double>> gyr, acc, mag;
  std::vector<Quat<double>> truth;
};

/// 30 s of turning about changing axes (up to about 100 deg/s), a constant gyro bias, white noise.
Window make_window(const Vec3<double>& bias_rad_s, double phase) {
  Window w;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  Quat<double> q(Eigen::AngleAxisd(0.3 + phase, Vec3<double>(0.2, 1.0, 0.4).normalized()));
  const Vec3<double> up(0.0, 0.0, 9.81);
  const Vec3<double> field(0.0, 20.0, -44.0);
  const std::size_t count = static_cast<std::size_t>(30.0 * kRate);
  for (std::size_t k = 0; k < count; ++k) {
    const double t = static_cast<double>(k) / kRate;
    const Vec3<double> rate(1.2 * std::sin(1.3 * t + phase), 0.9 * std::sin(0.7 * t + 1.0), 0.8 * std::cos(0.9 * t));
    if (k > 0) {
      q = (q * Quat<double>(Eigen::AngleAxisd(rate.norm() / kRate, rate.normalized()))).normalized();
    }
    w.truth.push_back(q);
    w.gyr.push_back(rate + bias_rad_s + Vec3<double>(n(rng), n(rng), n(rng)) * 0.002);
    w.acc.push_back(q.conjugate() * up + Vec3<double>(n(rng), n(rng), n(rng)) * 0.02);
    w.mag.push_back(q.conjugate() * field + Vec3<double>(n(rng), n(rng), n(rng)) * 0.3);
  }
  return w;
}

TEST(Smoother, NineDIsSettledFromTheFirstSampleAndBeatsTheCausalFilter) {
  const Window w = make_window(Vec3<double>(0.008, -0.006, 0.005), 0.0);  // about 0.5 deg/s per axis
  const fusion::Params<double> p = host::params_double(fusion::Params<float>{});
  host::SmootherStats stats;
  const std::vector<Quat<double>> q = host::smooth_imu(w.gyr, w.acc, w.mag, 1.0 / kRate, p, &stats);
  ASSERT_EQ(q.size(), w.truth.size());
  auto f = *fusion::OrientationFilter<double>::make(p, 1.0 / kRate);
  double smooth_max = 0.0;
  double causal_max = 0.0;
  double smooth_first = 0.0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    static_cast<void>(f.update(w.gyr[i], w.acc[i], w.mag[i]));
    smooth_max = std::max(smooth_max, angle_deg(q[i], w.truth[i]));
    causal_max = std::max(causal_max, angle_deg(f.quat_9d(), w.truth[i]));
    if (i < 200) {
      smooth_first = std::max(smooth_first, angle_deg(q[i], w.truth[i]));
    }
  }
  EXPECT_LT(smooth_first, 2.0);
  EXPECT_LT(smooth_max, 2.0);
  EXPECT_LT(smooth_max, causal_max);  // the causal filter's start-up and lag are what the smoother removes
}

TEST(Smoother, SixDTakesEachHeadingFromTheRecording) {
  io::Recording rec;
  const std::array<double, 3> yaw_deg = {40.0, -75.0, 160.0};  // each IMU's 6D heading offset in the recording
  std::array<Window, 3> w = {make_window(Vec3<double>::Zero(), 0.0), make_window(Vec3<double>::Zero(), 0.5),
                             make_window(Vec3<double>::Zero(), 1.0)};
  const std::size_t n = w[0].truth.size();
  rec.t_s.resize(n);
  rec.rows.resize(n);
  rec.has_imu = {true, true, true};
  rec.has_quat = {true, true, true};
  rec.has_mag = {false, false, false};
  for (std::size_t i = 0; i < n; ++i) {
    rec.t_s[i] = static_cast<double>(i) / kRate;
    for (std::size_t s = 0; s < 3; ++s) {
      io::ImuRow& r = rec.rows[i][s];
      // A recorded orientation with its heading offset and a drifting 3-deg tilt error: the smoother keeps the
      // heading offset (the mean over the window) and replaces the rest.
      const Quat<double> off(Eigen::AngleAxisd(yaw_deg[s] / kDeg, Vec3<double>::UnitZ()));
      const Quat<double> tilt(Eigen::AngleAxisd(3.0 / kDeg * std::sin(0.2 * rec.t_s[i]), Vec3<double>::UnitX()));
      const Quat<double> qr = tilt * off * w[s].truth[i];
      r.quat_wxyz = {qr.w(), qr.x(), qr.y(), qr.z()};
      for (int c = 0; c < 3; ++c) {
        r.gyr_rad_s[static_cast<std::size_t>(c)] = w[s].gyr[i](c);
        r.acc_mps2[static_cast<std::size_t>(c)] = w[s].acc[i](c);
      }
    }
  }
  const auto report = host::smooth_recording(&rec, host::params_double(fusion::Params<float>{}));
  ASSERT_TRUE(report.has_value()) << report.error();
  EXPECT_EQ(report->mode, host::FusionMode::k6d);
  EXPECT_TRUE(report->heading_from_recording);
  for (std::size_t s = 0; s < 3; ++s) {
    const Quat<double> off(Eigen::AngleAxisd(yaw_deg[s] / kDeg, Vec3<double>::UnitZ()));
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& a = rec.rows[i][s].quat_wxyz;
      worst = std::max(worst, angle_deg(Quat<double>(a[0], a[1], a[2], a[3]), off * w[s].truth[i]));
    }
    EXPECT_LT(worst, 2.0) << "IMU " << s;
  }
}

TEST(Smoother, RefusesNonUniformSampling) {
  io::Recording rec;
  rec.t_s = {0.0, 0.01, 0.02, 0.05, 0.06};
  rec.rows.resize(rec.t_s.size());
  rec.has_imu = {true, true, true};
  const auto report = host::smooth_recording(&rec, host::params_double(fusion::Params<float>{}));
  ASSERT_FALSE(report.has_value());
  EXPECT_NE(report.error().find("non-uniform"), std::string::npos);
}

}  // namespace
}  // namespace legcal
