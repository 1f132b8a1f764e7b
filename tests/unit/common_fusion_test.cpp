// Orientation filter (common/fusion): behaviour on synthetic motion with known truth, and on a real BROAD excerpt
// against its optical reference. Truth is integrated here in double, independently of the filter.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/datasets/broad.hpp"
#include "legcal/fusion/fusion.hpp"
#include "legcal/host/fuse.hpp"

#ifndef LEGCAL_TEST_DATA_DIR
#define LEGCAL_TEST_DATA_DIR "tests/data"
#endif

namespace legcal {
namespace {

using Filter = fusion::OrientationFilter<float>;
constexpr double kDeg = 180.0 / 3.14159265358979323846;
const Vec3<double> kGravityUp(0.0, 0.0, 9.81);
const Vec3<double> kEarthFieldEnu(0.0, 20.0, -44.0);  // north and down, Berlin-like dip

Filter make_filter(double rate_hz, const fusion::Params<float>& p = {}) {
  auto f = Filter::make(p, static_cast<float>(1.0 / rate_hz));
  EXPECT_TRUE(f.has_value());
  return *f;
}

double angle_deg(const Quat<double>& a, const Quat<double>& b) {
  const double w = std::abs((a * b.conjugate()).w());
  return 2.0 * std::acos(std::min(w, 1.0)) * kDeg;
}

/// BROAD's split of the error e = est * inv(ref) (global frame): heading about z, inclination the rest.
void split_error(const Quat<double>& est, const Quat<double>& ref, double* heading_deg, double* incl_deg) {
  const Quat<double> e = est * ref.conjugate();
  const double w = std::abs(e.w());
  const double z = std::abs(e.z());
  *heading_deg = 2.0 * std::atan2(z, w) * kDeg;
  *incl_deg = 2.0 * std::acos(std::min(std::sqrt(w * w + z * z), 1.0)) * kDeg;
}

/// Sensor samples along a known motion: the truth q_GS(t) starts at q0 and is integrated with fine substeps from
/// w(t) (sensor frame). Sample k is the state at t_k, and its gyro the rate held over [t_k, t_k+1]: the filter's
/// output after sample k is then compared with the truth at t_k+1.
struct Synth {
  double rate_hz = 200.0;
  Quat<double> q = Quat<double>::Identity();
  Vec3<double> bias_rad_s = Vec3<double>::Zero();
  double gyr_noise_rad_s = 0.0;
  double acc_noise_mps2 = 0.0;
  std::function<Vec3<double>(double)> extra_field_enu_ut = [](double) -> Vec3<double> { return Vec3<double>::Zero(); };
  std::mt19937 rng{7};

  struct Sample {
    Vec3<float> gyr, acc, mag;
    Quat<double> q_next;
  };

  Sample step(double t, const Vec3<double>& w_rad_s) {
    std::normal_distribution<double> n(0.0, 1.0);
    auto noise = [&](double s) -> Vec3<double> { return Vec3<double>(n(rng), n(rng), n(rng)) * s; };
    Sample out;
    const Vec3<double> acc = q.conjugate() * kGravityUp;
    const Vec3<double> mag = q.conjugate() * (kEarthFieldEnu + extra_field_enu_ut(t));
    out.acc = (acc + noise(acc_noise_mps2)).cast<float>();
    out.mag = mag.cast<float>();
    out.gyr = (w_rad_s + bias_rad_s + noise(gyr_noise_rad_s)).cast<float>();
    const double dt = 1.0 / rate_hz;
    const double angle = w_rad_s.norm() * dt;
    if (angle > 0.0) {
      q = (q * Quat<double>(Eigen::AngleAxisd(angle, w_rad_s.normalized()))).normalized();
    }
    out.q_next = q;
    return out;
  }
};

TEST(Fusion, MakeRejectsBadPeriodAndParams) {
  EXPECT_EQ(Filter::make({}, 0.0F).error(), fusion::FusionError::kBadSamplePeriod);
  EXPECT_EQ(Filter::make({}, std::nanf("")).error(), fusion::FusionError::kBadSamplePeriod);
  fusion::Params<float> p;
  p.tau_acc_s = -1.0F;
  EXPECT_EQ(Filter::make(p, 0.01F).error(), fusion::FusionError::kBadParams);
  EXPECT_TRUE(Filter::make({}, 0.01F).has_value());
}

TEST(Fusion, AtRestConvergesToGravityAndReportsValid) {
  // Tilted 40 degrees about an oblique axis, still, with sensor noise: gravity must end up on +z.
  Synth s;
  s.q = Quat<double>(Eigen::AngleAxisd(40.0 / kDeg, Vec3<double>(1.0, 2.0, 0.5).normalized()));
  s.gyr_noise_rad_s = 0.005;
  s.acc_noise_mps2 = 0.05;
  Filter f = make_filter(s.rate_hz);
  EXPECT_FALSE(f.valid());
  int samples = 0;
  for (; samples < 10 * 200; ++samples) {
    const auto x = s.step(samples / s.rate_hz, Vec3<double>::Zero());
    ASSERT_TRUE(f.update(x.gyr, x.acc).has_value());
  }
  EXPECT_TRUE(f.valid());
  EXPECT_TRUE(f.rest());
  const Vec3<double> up_in_sensor = s.q.conjugate() * Vec3<double>::UnitZ();
  const Vec3<double> est_up_in_sensor = f.quat_6d().cast<double>().conjugate() * Vec3<double>::UnitZ();
  EXPECT_LT(std::acos(std::min(up_in_sensor.dot(est_up_in_sensor), 1.0)) * kDeg, 0.3);
  EXPECT_TRUE(f.quat_6d().coeffs().allFinite());
}

TEST(Fusion, ValidOnlyAfterTheSettlingTime) {
  fusion::Params<float> p;
  p.valid_after_s = 1.0F;
  Filter f = make_filter(100.0, p);
  Synth s;
  s.rate_hz = 100.0;
  for (int i = 0; i < 50; ++i) {
    const auto x = s.step(i / 100.0, Vec3<double>::Zero());
    ASSERT_TRUE(f.update(x.gyr, x.acc).has_value());
  }
  EXPECT_FALSE(f.valid());
  for (int i = 50; i < 110; ++i) {
    const auto x = s.step(i / 100.0, Vec3<double>::Zero());
    ASSERT_TRUE(f.update(x.gyr, x.acc).has_value());
  }
  EXPECT_TRUE(f.valid());
}

TEST(Fusion, FollowsAConstantTurnAboutTheVertical) {
  // 90 degrees about +z in 10 s, starting level and facing north: the analytic end is a quarter turn.
  Synth s;
  Filter f = make_filter(s.rate_hz);
  const Vec3<double> w(0.0, 0.0, (3.14159265358979323846 / 2.0) / 10.0);
  for (int i = 0; i < 2000; ++i) {
    const auto x = s.step(i / s.rate_hz, w);
    ASSERT_TRUE(f.update(x.gyr, x.acc, x.mag).has_value());
  }
  const Quat<double> expected(Eigen::AngleAxisd(3.14159265358979323846 / 2.0, Vec3<double>::UnitZ()));
  EXPECT_LT(angle_deg(f.quat_9d().cast<double>(), expected), 0.5);
  // 6D keeps the start heading as zero, so here it agrees with the ENU truth too.
  EXPECT_LT(angle_deg(f.quat_6d().cast<double>(), expected), 0.5);
}

TEST(Fusion, TracksAKnownThreeAxisRotationProfile) {
  Synth s;
  s.q = Quat<double>(Eigen::AngleAxisd(0.3, Vec3<double>(0.2, -1.0, 0.4).normalized()));
  s.gyr_noise_rad_s = 0.003;
  s.acc_noise_mps2 = 0.03;
  Filter f = make_filter(s.rate_hz);
  double worst_incl = 0.0;
  double worst_total = 0.0;
  for (int i = 0; i < 60 * 200; ++i) {
    const double t = i / s.rate_hz;
    const Vec3<double> w(1.2 * std::sin(0.9 * t), 0.8 * std::sin(0.5 * t + 1.0), 1.5 * std::cos(0.35 * t));
    const auto x = s.step(t, w);
    ASSERT_TRUE(f.update(x.gyr, x.acc, x.mag).has_value());
    if (t > 5.0) {
      double heading = 0.0;
      double incl = 0.0;
      split_error(f.quat_9d().cast<double>(), x.q_next, &heading, &incl);
      worst_incl = std::max(worst_incl, incl);
      worst_total = std::max(worst_total, angle_deg(f.quat_9d().cast<double>(), x.q_next));
    }
  }
  EXPECT_LT(worst_incl, 0.5);
  EXPECT_LT(worst_total, 1.0);
}

TEST(Fusion, EstimatesAConstantGyroBiasAtRest) {
  Synth s;
  s.bias_rad_s = Vec3<double>(0.01, -0.02, 0.015);  // 0.6, -1.1, 0.9 deg/s
  s.gyr_noise_rad_s = 0.003;
  s.acc_noise_mps2 = 0.03;
  Filter f = make_filter(s.rate_hz);
  for (int i = 0; i < 20 * 200; ++i) {
    const auto x = s.step(i / s.rate_hz, Vec3<double>::Zero());
    ASSERT_TRUE(f.update(x.gyr, x.acc).has_value());
  }
  EXPECT_TRUE(f.rest());
  EXPECT_LT((f.bias_rad_s().cast<double>() - s.bias_rad_s).norm(), 0.001);
}

TEST(Fusion, EstimatesAConstantGyroBiasWhileMoving) {
  // No rest phase at all (rest estimation off to be sure): only the inclination correction sees the bias, and a
  // motion that turns every sensor axis through the horizontal makes all three components observable.
  fusion::Params<float> p;
  p.rest_bias_estimation = false;
  Synth s;
  s.bias_rad_s = Vec3<double>(0.01, -0.02, 0.005);
  s.gyr_noise_rad_s = 0.003;
  s.acc_noise_mps2 = 0.03;
  Filter f = make_filter(s.rate_hz, p);
  for (int i = 0; i < 300 * 200; ++i) {
    const double t = i / s.rate_hz;
    const Vec3<double> w(0.8 * std::sin(0.7 * t), 0.6 * std::sin(0.45 * t + 1.0), 0.5 * std::cos(0.3 * t));
    const auto x = s.step(t, w);
    ASSERT_TRUE(f.update(x.gyr, x.acc).has_value());
  }
  EXPECT_FALSE(f.rest());
  EXPECT_LT((f.bias_rad_s().cast<double>() - s.bias_rad_s).norm() * kDeg, 0.1);  // deg/s
}

/// Heading error over a window in which a magnet near the sensor adds a field fixed in the world.
struct DisturbanceRun {
  double worst_heading_in_disturbance_deg = 0.0;
  bool flagged_during = false;
  bool flagged_after = true;
};

DisturbanceRun run_disturbance(bool rejection) {
  fusion::Params<float> p;
  p.mag_disturbance_rejection = rejection;
  Synth s;
  s.gyr_noise_rad_s = 0.002;
  s.acc_noise_mps2 = 0.02;
  // 25 uT east and up from 40 s to 60 s: norm and dip both change, heading would be pulled by ~30 degrees.
  s.extra_field_enu_ut = [](double t) -> Vec3<double> {
    return (t >= 40.0 && t < 60.0) ? Vec3<double>(25.0, 0.0, 10.0) : Vec3<double>::Zero();
  };
  Filter f = make_filter(s.rate_hz, p);
  DisturbanceRun r;
  for (int i = 0; i < 90 * 200; ++i) {
    const double t = i / s.rate_hz;
    // Slow sway (well below the "new field" rotation rate): the disturbance cannot pass for a new environment.
    const Vec3<double> w(0.1 * std::sin(0.8 * t), 0.1 * std::cos(0.6 * t), 0.12 * std::sin(0.25 * t));
    const auto x = s.step(t, w);
    EXPECT_TRUE(f.update(x.gyr, x.acc, x.mag).has_value());
    if (t >= 40.5 && t < 60.0) {
      double heading = 0.0;
      double incl = 0.0;
      split_error(f.quat_9d().cast<double>(), x.q_next, &heading, &incl);
      r.worst_heading_in_disturbance_deg = std::max(r.worst_heading_in_disturbance_deg, heading);
      r.flagged_during = r.flagged_during || f.mag_disturbed();
    }
    if (t > 75.0) {
      r.flagged_after = f.mag_disturbed();
    }
  }
  return r;
}

TEST(Fusion, RejectsAMagneticDisturbance) {
  const DisturbanceRun with = run_disturbance(true);
  EXPECT_TRUE(with.flagged_during);
  EXPECT_FALSE(with.flagged_after);
  EXPECT_LT(with.worst_heading_in_disturbance_deg, 2.0);
  // The same run without rejection shows the disturbance is large enough to matter.
  const DisturbanceRun without = run_disturbance(false);
  EXPECT_GT(without.worst_heading_in_disturbance_deg, 10.0);
}

TEST(Fusion, SkipsNonFiniteSamplesAndKeepsItsState) {
  Filter f = make_filter(100.0);
  ASSERT_TRUE(f.update(Vec3<float>::Zero(), Vec3<float>(0.0F, 0.0F, 9.81F)).has_value());
  const fusion::State<float> before = f.state();
  const auto r = f.update(Vec3<float>(std::nanf(""), 0.0F, 0.0F), Vec3<float>(0.0F, 0.0F, 9.81F));
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), fusion::FusionError::kNonFiniteInput);
  EXPECT_EQ(f.state().rejected_samples, 1U);
  EXPECT_EQ(f.state().q_is.coeffs(), before.q_is.coeffs());
  EXPECT_EQ(f.state().acc_count, before.acc_count);
}

TEST(Fusion, StateSnapshotReplaysBitExactly) {
  Synth s;
  s.gyr_noise_rad_s = 0.003;
  Filter f = make_filter(s.rate_hz);
  std::vector<Synth::Sample> xs;
  for (int i = 0; i < 4000; ++i) {
    const double t = i / s.rate_hz;
    xs.push_back(s.step(t, Vec3<double>(0.5 * std::sin(t), 0.3, -0.2 * std::cos(0.5 * t))));
  }
  for (std::size_t i = 0; i < 2000; ++i) {
    ASSERT_TRUE(f.update(xs[i].gyr, xs[i].acc, xs[i].mag).has_value());
  }
  const fusion::State<float> snapshot = f.state();
  for (std::size_t i = 2000; i < 4000; ++i) {
    ASSERT_TRUE(f.update(xs[i].gyr, xs[i].acc, xs[i].mag).has_value());
  }
  const Quat<float> first = f.quat_9d();
  Filter g = make_filter(s.rate_hz);
  g.set_state(snapshot);
  for (std::size_t i = 2000; i < 4000; ++i) {
    ASSERT_TRUE(g.update(xs[i].gyr, xs[i].acc, xs[i].mag).has_value());
  }
  EXPECT_EQ(g.quat_9d().coeffs(), first.coeffs());
  EXPECT_LE(sizeof(fusion::State<float>), 1024U);
}

TEST(BroadMetric, SplitsHeadingFromInclination) {
  const std::vector<std::array<double, 4>> ref(2, {1.0, 0.0, 0.0, 0.0});
  const double h = 10.0 / kDeg / 2.0;
  const std::vector<std::array<double, 4>> about_z(2, {std::cos(h), 0.0, 0.0, std::sin(h)});
  const std::vector<std::array<double, 4>> about_x(2, {std::cos(h), std::sin(h), 0.0, 0.0});
  const std::vector<bool> movement = {true, false};
  const auto ez = datasets::broad_errors(about_z, ref, movement);
  EXPECT_EQ(ez.samples, 1U);
  EXPECT_NEAR(ez.total_deg, 10.0, 1e-9);
  EXPECT_NEAR(ez.heading_deg, 10.0, 1e-9);
  EXPECT_NEAR(ez.inclination_deg, 0.0, 1e-6);
  const auto ex = datasets::broad_errors(about_x, ref, movement);
  EXPECT_NEAR(ex.heading_deg, 0.0, 1e-9);
  EXPECT_NEAR(ex.inclination_deg, 10.0, 1e-9);
}

/// tests/data/broad_01_28s_48s.bin (see tests/data/README.md): BROAD trial 01, seconds 28-48, int16.
struct Excerpt {
  double rate_hz = 0.0;
  datasets::BroadTrial trial;
};

bool load_excerpt(Excerpt* out) {
  const std::string path = std::string(LEGCAL_TEST_DATA_DIR) + "/broad_01_28s_48s.bin";
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    return false;
  }
  char magic[4] = {};
  std::uint32_t version = 0;
  std::uint32_t n = 0;
  float rate = 0.0F;
  bool ok = std::fread(magic, 1, 4, f) == 4 && std::fread(&version, 4, 1, f) == 1 && std::fread(&n, 4, 1, f) == 1 &&
            std::fread(&rate, 4, 1, f) == 1 && std::string(magic, 4) == "LCBX" && version == 1;
  std::vector<std::int16_t> d(static_cast<std::size_t>(n) * 14U);
  ok = ok && std::fread(d.data(), 2, d.size(), f) == d.size();
  std::fclose(f);
  if (!ok) {
    return false;
  }
  datasets::BroadTrial& t = out->trial;
  t.rate_hz = static_cast<double>(rate);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int16_t* r = &d[i * 14U];
    t.gyr_rad_s.push_back({r[0] * 1e-3, r[1] * 1e-3, r[2] * 1e-3});
    t.acc_mps2.push_back({r[3] * 1e-3, r[4] * 1e-3, r[5] * 1e-3});
    t.mag_ut.push_back({r[6] * 1e-2, r[7] * 1e-2, r[8] * 1e-2});
    std::array<double, 4> q{};
    for (int k = 0; k < 4; ++k) {
      q[static_cast<std::size_t>(k)] = r[9 + k] == INT16_MIN ? std::nan("") : r[9 + k] / 3e4;
    }
    t.opt_quat_wxyz.push_back(q);
    t.movement.push_back(r[13] != 0);
  }
  out->rate_hz = t.rate_hz;
  return true;
}

TEST(Fusion, BroadExcerptAgreesWithTheOpticalReference) {
  Excerpt x;
  ASSERT_TRUE(load_excerpt(&x)) << "tests/data/broad_01_28s_48s.bin missing or malformed";
  ASSERT_NEAR(x.rate_hz, 285.714, 0.01);
  ASSERT_GT(x.trial.size(), 5000U);
  const auto q9 = datasets::run_filter(x.trial, fusion::Params<float>{}, host::FusionMode::k9d);
  const auto q6 = datasets::run_filter(x.trial, fusion::Params<float>{}, host::FusionMode::k6d);
  // Independent of datasets::broad_errors: the error over the movement samples, computed here.
  double sum_total = 0.0;
  double sum_incl9 = 0.0;
  double sum_incl6 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < x.trial.size(); ++i) {
    const auto& r = x.trial.opt_quat_wxyz[i];
    if (!x.trial.movement[i] || !std::isfinite(r[0])) {
      continue;
    }
    const Quat<double> ref = Quat<double>(r[0], r[1], r[2], r[3]).normalized();
    const Quat<double> e9(q9[i][0], q9[i][1], q9[i][2], q9[i][3]);
    const Quat<double> e6(q6[i][0], q6[i][1], q6[i][2], q6[i][3]);
    double heading = 0.0;
    double incl = 0.0;
    split_error(e9, ref, &heading, &incl);
    sum_incl9 += incl * incl;
    sum_total += std::pow(angle_deg(e9, ref), 2);
    split_error(e6, ref, &heading, &incl);
    sum_incl6 += incl * incl;
    ++n;
  }
  ASSERT_GT(n, 2000U);  // the excerpt holds about 14 s of the movement phase
  const double dn = static_cast<double>(n);
  std::printf("BROAD excerpt: 9D total %.3f deg, 9D inclination %.3f deg, 6D inclination %.3f deg\n",
              std::sqrt(sum_total / dn), std::sqrt(sum_incl9 / dn), std::sqrt(sum_incl6 / dn));
  // Bounds a fifth above the measured 2.77, 0.24 and 0.24 deg (a filter change that moves them re-measures them).
  EXPECT_LT(std::sqrt(sum_total / dn), 3.3);
  EXPECT_LT(std::sqrt(sum_incl9 / dn), 0.29);
  EXPECT_LT(std::sqrt(sum_incl6 / dn), 0.29);
}

TEST(FuseRecording, AddsQuaternionsToASingleImuFileAndChecksMag) {
  io::Recording rec;
  rec.has_imu = {false, true, false};
  Synth s;
  for (int i = 0; i < 600; ++i) {
    const auto x = s.step(i / s.rate_hz, Vec3<double>(0.0, 0.0, 0.2));
    rec.t_s.push_back(i / s.rate_hz);
    std::array<io::ImuRow, io::kImuCount> row{};
    for (int a = 0; a < 3; ++a) {
      row[1].acc_mps2[static_cast<std::size_t>(a)] = static_cast<double>(x.acc(a));
      row[1].gyr_rad_s[static_cast<std::size_t>(a)] = static_cast<double>(x.gyr(a));
    }
    rec.rows.push_back(row);
  }
  io::Recording copy = rec;
  EXPECT_FALSE(host::fuse_recording(&copy, host::FusionMode::k9d, {}).has_value());  // no mag columns
  EXPECT_FALSE(copy.has_quat[1]);
  EXPECT_EQ(host::default_mode(rec), host::FusionMode::k6d);
  const auto report = host::fuse_recording(&rec, host::FusionMode::k6d, {});
  ASSERT_TRUE(report.has_value());
  EXPECT_TRUE(rec.has_quat[1]);
  EXPECT_FALSE(rec.has_quat[0]);
  EXPECT_FALSE(rec.has_quat[2]);
  const auto& q = rec.rows.back()[1].quat_wxyz;
  const Quat<double> truth = s.q;
  EXPECT_LT(angle_deg(Quat<double>(q[0], q[1], q[2], q[3]), truth), 0.5);
}

}  // namespace
}  // namespace legcal
