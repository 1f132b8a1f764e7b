// Sensor and orientation error models, determinism, Table 1 statistic, configuration checks.
#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "legcal/sim/simulator.hpp"

namespace legcal::sim {
namespace {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;
constexpr double kPi = 3.14159265358979323846;

Vec3 vec_of(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}
Quat quat_of(const io::ImuRow& r) {
  return Quat(r.quat_wxyz[0], r.quat_wxyz[1], r.quat_wxyz[2], r.quat_wxyz[3]);
}

SimConfig short_config(std::uint64_t seed = 21) {
  SimConfig c;
  c.motion_type = 2;
  c.seed = seed;
  c.duration_s = 30.0;
  return c;
}

bool same_recording(const io::Recording& a, const io::Recording& b) {
  if (a.t_s != b.t_s || a.has_imu != b.has_imu || a.has_mag != b.has_mag || a.has_quat != b.has_quat) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      const io::ImuRow& x = a.rows[k][s];
      const io::ImuRow& y = b.rows[k][s];
      if (x.acc_mps2 != y.acc_mps2 || x.gyr_rad_s != y.gyr_rad_s || x.mag_ut != y.mag_ut ||
          x.quat_wxyz != y.quat_wxyz) {
        return false;
      }
    }
  }
  return true;
}

TEST(SimDeterminism, SameSeedSameOutputDifferentSeedDifferentMounting) {
  SimConfig c = short_config();
  c.noise = consumer_mems();
  const SimOutput a = simulate(c);
  const SimOutput b = simulate(c);
  EXPECT_TRUE(same_recording(a.rec, b.rec));
  EXPECT_EQ(truth_to_json(a.truth, c).dump(), truth_to_json(b.truth, c).dump());

  SimConfig c2 = c;
  c2.seed = c.seed + 1;
  const SimOutput d = simulate(c2);
  for (std::size_t s = 0; s < io::kImuCount; ++s) EXPECT_NE(a.truth.mount_quat_wxyz[s], d.truth.mount_quat_wxyz[s]);
  EXPECT_NE(a.truth.l_mA, d.truth.l_mA);
  EXPECT_FALSE(same_recording(a.rec, d.rec));
}

TEST(SimDeterminism, GeometryIndependentOfMotionTypeAndNoise) {
  SimConfig c1 = short_config(5);
  c1.motion_type = 1;
  SimConfig c2 = short_config(5);
  c2.noise = consumer_mems();
  const LowerBodyModel m1(c1);
  const LowerBodyModel m2(c2);
  EXPECT_EQ(m1.truth().mount_quat_wxyz, m2.truth().mount_quat_wxyz);
  EXPECT_EQ(m1.truth().l_mA, m2.truth().l_mA);
  EXPECT_EQ(m1.truth().l_mB, m2.truth().l_mB);
  EXPECT_EQ(m1.truth().l_nB_anatomical, m2.truth().l_nB_anatomical);
}

TEST(SimGeometry, AlignedMountingAndForcedLeverArms) {
  SimConfig c = short_config();
  c.random_mounting = false;
  c.l_mA = std::array<double, 3>{0.05, 0.09, 0.03};
  c.l_mB = std::array<double, 3>{-0.17, 0.004, 0.03};
  const LowerBodyModel m(c);
  for (const auto& q : m.truth().mount_quat_wxyz) EXPECT_EQ(q, (std::array<double, 4>{1, 0, 0, 0}));
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(m.truth().l_mA[i], (*c.l_mA)[i], 1e-15);
    EXPECT_NEAR(m.truth().l_mB[i], (*c.l_mB)[i], 1e-15);
  }
  // Aligned: the hip flexion axis is the thigh's mediolateral axis.
  EXPECT_EQ(m.truth().hip_axis_B, (std::array<double, 3>{0, 1, 0}));
}

TEST(SimSensors, WhiteNoiseHasTheConfiguredStd) {
  const SimConfig clean = short_config();
  SimConfig noisy = clean;
  noisy.noise.gyr_noise_rad_s = 0.01;
  noisy.noise.acc_noise_mps2 = 0.05;
  noisy.noise.mag_noise_ut = 0.5;
  const SimOutput a = simulate(clean);
  const SimOutput b = simulate(noisy);
  double sg = 0, sa = 0, sm = 0, mg = 0;
  double n = 0;
  for (std::size_t k = 0; k < a.rec.size(); ++k) {
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      for (std::size_t i = 0; i < 3; ++i) {
        const double eg = b.rec.rows[k][s].gyr_rad_s[i] - a.rec.rows[k][s].gyr_rad_s[i];
        const double ea = b.rec.rows[k][s].acc_mps2[i] - a.rec.rows[k][s].acc_mps2[i];
        const double em = b.rec.rows[k][s].mag_ut[i] - a.rec.rows[k][s].mag_ut[i];
        sg += eg * eg;
        sa += ea * ea;
        sm += em * em;
        mg += eg;
        n += 1;
      }
    }
  }
  // Sample std of N normal draws has relative std 1/sqrt(2N) (~0.3 % here): 2 % is over six sigma.
  EXPECT_NEAR(std::sqrt(sg / n), 0.01, 0.02 * 0.01);
  EXPECT_NEAR(std::sqrt(sa / n), 0.05, 0.02 * 0.05);
  EXPECT_NEAR(std::sqrt(sm / n), 0.5, 0.02 * 0.5);
  EXPECT_NEAR(mg / n, 0.0, 6.0 * 0.01 / std::sqrt(n));
  // Orientation stays exact when only the inertial sensors are noisy.
  EXPECT_EQ(a.rec.rows.back()[1].quat_wxyz, b.rec.rows.back()[1].quat_wxyz);
}

TEST(SimSensors, BiasIsConstantScaleIsProportionalSaturationClips) {
  const SimConfig clean = short_config();
  SimConfig biased = clean;
  biased.noise.gyr_bias_rad_s = 0.01;
  const SimOutput a = simulate(clean);
  const SimOutput b = simulate(biased);
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    for (std::size_t i = 0; i < 3; ++i) {
      const double b0 = b.rec.rows[0][s].gyr_rad_s[i] - a.rec.rows[0][s].gyr_rad_s[i];
      EXPECT_NE(b0, 0.0);
      for (std::size_t k = 0; k < a.rec.size(); k += 97) {
        EXPECT_NEAR(b.rec.rows[k][s].gyr_rad_s[i] - a.rec.rows[k][s].gyr_rad_s[i], b0, 1e-12);
      }
    }
  }
  SimConfig scaled = clean;
  scaled.noise.acc_scale_err = 0.01;
  const SimOutput c = simulate(scaled);
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    const double r0 = c.rec.rows[10][s].acc_mps2[2] / a.rec.rows[10][s].acc_mps2[2];
    EXPECT_NEAR(r0, 1.0, 0.06);  // six sigma of the drawn scale error
    EXPECT_NEAR(c.rec.rows[500][s].acc_mps2[2] / a.rec.rows[500][s].acc_mps2[2], r0, 1e-12);
  }
  SimConfig clipped = clean;
  clipped.noise.acc_range_mps2 = 8.0;
  clipped.noise.gyr_range_rad_s = 1.0;
  const SimOutput d = simulate(clipped);
  bool hit_acc = false, hit_gyr = false;
  for (const auto& row : d.rec.rows) {
    for (const io::ImuRow& r : row) {
      for (std::size_t i = 0; i < 3; ++i) {
        ASSERT_LE(std::abs(r.acc_mps2[i]), 8.0);
        ASSERT_LE(std::abs(r.gyr_rad_s[i]), 1.0);
        hit_acc = hit_acc || std::abs(r.acc_mps2[i]) == 8.0;
        hit_gyr = hit_gyr || std::abs(r.gyr_rad_s[i]) == 1.0;
      }
    }
  }
  EXPECT_TRUE(hit_acc);
  EXPECT_TRUE(hit_gyr);
}

TEST(SimSensors, MagnetometerSeesTheEarthFieldInTheImuFrame) {
  const SimOutput a = simulate(short_config());
  for (std::size_t k = 0; k < a.rec.size(); k += 37) {
    for (const io::ImuRow& r : a.rec.rows[k]) {
      EXPECT_LT((quat_of(r).toRotationMatrix() * vec_of(r.mag_ut) - kEarthField_ut).norm(), 1e-12);
    }
  }
}

TEST(SimOrientationErrors, HeadingOffsetIsConstantAboutVertical) {
  const SimConfig clean = short_config();
  SimConfig c = clean;
  c.noise.ori_heading_offset_deg = 5.0;
  const SimOutput a = simulate(clean);
  const SimOutput b = simulate(c);
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    const Eigen::AngleAxisd e0(quat_of(b.rec.rows[0][s]) * quat_of(a.rec.rows[0][s]).conjugate());
    EXPECT_GT(e0.angle(), 1e-6);
    EXPECT_LT(e0.angle(), 6.0 * 5.0 * kPi / 180.0);
    EXPECT_NEAR(std::abs(e0.axis().z()), 1.0, 1e-9);
    for (std::size_t k = 0; k < a.rec.size(); k += 101) {
      const Quat e = quat_of(b.rec.rows[k][s]) * quat_of(a.rec.rows[k][s]).conjugate();
      EXPECT_LT(e.angularDistance(Quat(e0)), 1e-9);
    }
  }
}

TEST(SimMagDisturbance, FieldAndHeadingErrorOnlyWhereTheEpisodesAre) {
  const SimConfig clean = short_config();
  SimConfig c = clean;
  c.noise.mag_disturbance_episodes = 2;
  c.noise.mag_disturbance_duration_s = 4.0;
  c.noise.mag_disturbance_ut = 30.0;
  c.noise.mag_disturbance_heading_deg = 6.0;
  const SimOutput a = simulate(clean);
  const SimOutput b = simulate(c);
  ASSERT_EQ(b.truth.mag_disturbances.size(), 2U * io::kImuCount);
  EXPECT_TRUE(a.truth.mag_disturbances.empty());
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    std::size_t inside = 0;
    for (std::size_t k = 0; k < b.rec.size(); ++k) {
      const double t = b.rec.t_s[k];
      const MagDisturbance* in = nullptr;
      bool after_any = false;
      for (const MagDisturbance& d : b.truth.mag_disturbances) {
        if (static_cast<std::size_t>(d.imu) != s) continue;
        if (t >= d.t0_s && t < d.t1_s) in = &d;
        after_any = after_any || t >= d.t0_s;
      }
      // The magnetometer: the earth field plus exactly the episode's field, in the IMU frame (true orientation).
      const Quat q_true = quat_of(a.rec.rows[k][s]);
      const Vec3 field_G = q_true.toRotationMatrix() * vec_of(b.rec.rows[k][s].mag_ut) - kEarthField_ut;
      const Vec3 expected = in != nullptr ? vec_of(in->field_G_ut) : Vec3::Zero();
      if (in != nullptr && k > 0 && b.rec.t_s[k - 1] >= in->t0_s) ++inside;
      EXPECT_LT((field_G - expected).norm(), 1e-9) << "IMU " << s << " t " << t;
      // The orientation output: a pure heading error, zero before the first episode.
      const Eigen::AngleAxisd e(quat_of(b.rec.rows[k][s]) * q_true.conjugate());
      if (!after_any) {
        EXPECT_LT(e.angle(), 1e-12);
      } else if (e.angle() > 1e-9) {
        EXPECT_NEAR(std::abs(e.axis().z()), 1.0, 1e-6);
        EXPECT_LT(e.angle(), 2.0 * 6.0 * kPi / 180.0 + 1e-9);
      }
    }
    EXPECT_GT(inside, 0U);
  }
  // With one episode per IMU, the heading error peaks at its end and has mostly decayed 30 s (3 time constants)
  // later.
  SimConfig one = c;
  one.noise.mag_disturbance_episodes = 1;
  one.duration_s = 60.0;
  SimConfig one_clean = clean;
  one_clean.duration_s = 60.0;
  const SimOutput o = simulate(one);
  const SimOutput oc = simulate(one_clean);
  for (const MagDisturbance& d : o.truth.mag_disturbances) {
    const auto s = static_cast<std::size_t>(d.imu);
    auto heading_deg = [&](double t_s) {
      const auto k = std::min(static_cast<std::size_t>(std::floor(t_s * one.rate_hz)), o.rec.size() - 1);
      return Eigen::AngleAxisd(quat_of(o.rec.rows[k][s]) * quat_of(oc.rec.rows[k][s]).conjugate()).angle() * 180.0 /
             kPi;
    };
    EXPECT_NEAR(heading_deg(d.t1_s - 0.01), 6.0, 0.1);
    if (d.t1_s + 30.0 < one.duration_s) {
      EXPECT_LT(heading_deg(d.t1_s + 30.0), 6.0 * 0.06);
    }
  }
}

TEST(SimMagDisturbance, NoEpisodesLeavesTheBytesUnchanged) {
  SimConfig c = short_config();
  c.noise = consumer_mems();
  SimConfig d = c;
  d.noise.mag_disturbance_ut = 50.0;  // no episodes: the field size must not matter
  EXPECT_TRUE(same_recording(simulate(c).rec, simulate(d).rec));
}

TEST(SimOrientationErrors, TiltRandomWalkGrowsLikeSqrtTimeAboutHorizontalAxes) {
  constexpr double kRw_deg_sqrt_s = 0.5;
  double sum_sq_rad2 = 0.0;
  int count = 0;
  double t_end_s = 0.0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SimConfig clean = short_config(seed);
    clean.motion_type = 0;
    clean.duration_s = 10.0;
    clean.rate_hz = 50.0;
    SimConfig c = clean;
    c.noise.ori_tilt_rw_deg_sqrt_s = kRw_deg_sqrt_s;
    const SimOutput a = simulate(clean);
    const SimOutput b = simulate(c);
    t_end_s = a.rec.t_s.back();
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      EXPECT_EQ(a.rec.rows[0][s].quat_wxyz, b.rec.rows[0][s].quat_wxyz);  // aligned at start-up
      const Eigen::AngleAxisd e(quat_of(b.rec.rows.back()[s]) * quat_of(a.rec.rows.back()[s]).conjugate());
      EXPECT_LT(std::abs(e.axis().z()), 1e-9);
      sum_sq_rad2 += e.angle() * e.angle();
      ++count;
    }
  }
  // Two independent horizontal random walks: E[angle^2] = 2 sigma^2 T. 30 samples of a chi^2(2)-like variable:
  // the mean is within a factor of 2 with overwhelming probability.
  const double expected = 2.0 * std::pow(kRw_deg_sqrt_s * kPi / 180.0, 2) * t_end_s;
  EXPECT_GT(sum_sq_rad2 / count, 0.5 * expected);
  EXPECT_LT(sum_sq_rad2 / count, 2.0 * expected);
}

TEST(SimSensors, ConsumerMemsNumbersFollowTheDatasheet) {
  const NoiseConfig n = consumer_mems(100.0);
  // 0.015 dps/sqrt(Hz) over 50 Hz; 230 ug/sqrt(Hz) over 50 Hz.
  EXPECT_NEAR(n.gyr_noise_rad_s, 0.015 * kPi / 180.0 * std::sqrt(50.0), 1e-12);
  EXPECT_NEAR(n.acc_noise_mps2, 230e-6 * 9.80665 * std::sqrt(50.0), 1e-12);
  EXPECT_NEAR(consumer_mems(400.0).gyr_noise_rad_s, 2.0 * n.gyr_noise_rad_s, 1e-12);
  EXPECT_GT(n.acc_range_mps2, 100.0);
}

TEST(SimTable1, StatisticOfAKnownRecording) {
  io::Recording rec;
  rec.has_imu = {true, false, true};
  for (int k = 0; k < 4; ++k) {
    rec.t_s.push_back(k);
    std::array<io::ImuRow, io::kImuCount> row{};
    row[0].gyr_rad_s = {1.0, 2.0, 4.0};
    row[2].gyr_rad_s = k % 2 == 0 ? std::array<double, 3>{1, -1, 0} : std::array<double, 3>{0, 0, 0};
    rec.rows.push_back(row);
  }
  const Table1 t = table1_statistic(rec);
  EXPECT_EQ(t[0], (std::array<double, 3>{1.0, 9.0, 4.0}));
  EXPECT_EQ(t[1], (std::array<double, 3>{0.0, 0.0, 0.0}));
  EXPECT_EQ(t[2], (std::array<double, 3>{2.0, 0.5, 0.5}));
}

TEST(SimTable1, TypeTwoVariesMoreThanTypeOne) {
  Table1 sum1{}, sum2{};
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SimConfig c = short_config(seed);
    c.duration_s = 30.0;
    c.motion_type = 1;
    const Table1 t1 = table1_statistic(simulate(c).rec);
    c.motion_type = 2;
    const Table1 t2 = table1_statistic(simulate(c).rec);
    for (std::size_t s = 0; s < 3; ++s) {
      for (std::size_t p = 0; p < 3; ++p) {
        sum1[s][p] += t1[s][p];
        sum2[s][p] += t2[s][p];
      }
    }
  }
  for (std::size_t s = 0; s < 3; ++s) {
    EXPECT_GT(sum2[s][0] + sum2[s][1] + sum2[s][2], 1.5 * (sum1[s][0] + sum1[s][1] + sum1[s][2])) << s;
  }
}

TEST(SimConfigChecks, BadConfigurationsThrow) {
  SimConfig c = short_config();
  c.motion_type = 3;
  EXPECT_THROW((void)simulate(c), std::invalid_argument);
  c = short_config();
  c.rate_hz = 0.0;
  EXPECT_THROW((void)simulate(c), std::invalid_argument);
  c = short_config();
  c.duration_s = std::nan("");
  EXPECT_THROW((void)simulate(c), std::invalid_argument);
  c = short_config();
  c.noise.gyr_noise_rad_s = -1.0;
  EXPECT_THROW((void)simulate(c), std::invalid_argument);
}

TEST(SimOutputShape, ColumnsTimesAndComments) {
  SimConfig c = short_config();
  c.duration_s = 2.0;
  c.rate_hz = 50.0;
  c.with_mag = false;
  c.with_orientation = false;
  const SimOutput o = simulate(c);
  ASSERT_EQ(o.rec.size(), 100U);
  EXPECT_EQ(o.rec.rows.size(), 100U);
  EXPECT_DOUBLE_EQ(o.rec.t_s[99], 99.0 / 50.0);
  EXPECT_EQ(o.rec.has_mag, (std::array<bool, 3>{false, false, false}));
  EXPECT_EQ(o.rec.has_quat, (std::array<bool, 3>{false, false, false}));
  EXPECT_FALSE(o.rec.comments.empty());
  const nlohmann::json j = truth_to_json(o.truth, c);
  for (const char* key : {"l_mA", "l_mB", "l_nB", "l_nC", "l_nB_anatomical", "l_nC_anatomical", "hip_axis_B",
                          "knee_axis_B", "knee_axis_C", "config"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["config"]["seed"].get<std::uint64_t>(), c.seed);
  EXPECT_FALSE(j["knee_hinge"].get<bool>());  // type 2
}

}  // namespace
}  // namespace legcal::sim
