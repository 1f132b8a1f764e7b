// host::check_recording on synthetic recordings: each refusal names what is wrong, and the near misses a real
// or simulated window produces (a quantized periodic peak, a pelvis that never rests) are not refused.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "legcal/host/calibration.hpp"

namespace legcal::host {
namespace {

// 20 s at 100 Hz: A still, B and C swinging, gravity along z.
io::Recording swing(std::size_t n = 2000, double rate_hz = 100.0) {
  io::Recording r;
  r.has_imu = {true, true, true};
  r.t_s.resize(n);
  r.rows.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    r.t_s[i] = t;
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      const double amp = 2.0 * static_cast<double>(s);
      r.rows[i][s].acc_mps2 = {0.5 * amp * std::sin(6.0 * t), 0.0, 9.81};
      r.rows[i][s].gyr_rad_s = {amp * std::sin(6.2831853 * t), 0.3 * amp * std::cos(6.2831853 * t), 0.0};
    }
  }
  return r;
}

std::string error_of(const io::Recording& r) {
  const auto c = check_recording(r);
  return c ? std::string() : c.error();
}

TEST(InputChecks, AnOrdinaryWindowPasses) { EXPECT_EQ(error_of(swing()), ""); }

TEST(InputChecks, AQuantizedPeriodicPeakThatIsNoSensorRangeIsNotSaturation) {
  io::Recording r = swing();
  for (auto& row : r.rows) {  // every stride peaks at exactly the same count
    for (auto& imu : row) {
      for (double& v : imu.gyr_rad_s) {
        v = std::round(v / 0.05) * 0.05;
      }
    }
  }
  EXPECT_EQ(error_of(r), "");
}

TEST(InputChecks, ClippedAtARangeIsSaturation) {
  io::Recording r = swing();
  const double fs_rad_s = 250.0 * 3.14159265358979 / 180.0;  // C swings to 4 rad/s: the 250 dps range clips it
  for (auto& row : r.rows) {
    for (double& v : row[2].gyr_rad_s) {
      v = std::max(-fs_rad_s, std::min(fs_rad_s, v * 1.5));
    }
  }
  EXPECT_NE(error_of(r).find("IMU C gyr_x: saturated"), std::string::npos) << error_of(r);
}

TEST(InputChecks, TwoSamplesAtTheRangeAreNotYetSaturation) {
  io::Recording r = swing();
  r.rows[100][1].acc_mps2[0] = 16.0 * 9.80665;
  r.rows[900][1].acc_mps2[0] = -16.0 * 9.80665;
  EXPECT_EQ(error_of(r), "");
  r.rows[1500][1].acc_mps2[0] = 16.0 * 9.80665;
  EXPECT_NE(error_of(r).find("IMU B acc_x: saturated, 3 samples"), std::string::npos) << error_of(r);
}

TEST(InputChecks, AccelerationInGIsNamedAtRest) {
  io::Recording r = swing();
  for (auto& row : r.rows) {
    for (double& v : row[0].acc_mps2) {
      v /= 9.80665;
    }
  }
  const std::string e = error_of(r);
  EXPECT_NE(e.find("IMU A: median |acc| at rest is 1"), std::string::npos) << e;
  EXPECT_NE(e.find("in g"), std::string::npos) << e;
}

TEST(InputChecks, VigorousMotionWithoutRestIsStillMetresPerSecondSquared) {
  io::Recording r = swing();
  for (std::size_t i = 0; i < r.size(); ++i) {  // a shank that never rests, median |acc| about 2.3 g
    r.rows[i][2].acc_mps2 = {18.0 * std::sin(9.0 * r.t_s[i]), 12.0, 9.81};
  }
  EXPECT_EQ(error_of(r), "");
  for (auto& row : r.rows) {  // the same in g is caught over the window
    for (double& v : row[2].acc_mps2) {
      v /= 9.80665;
    }
  }
  EXPECT_NE(error_of(r).find("IMU C: median |acc| over the window is 2"), std::string::npos) << error_of(r);
  EXPECT_NE(error_of(r).find("in g"), std::string::npos) << error_of(r);
}

TEST(InputChecks, GravityRemovedIsNotMistakenForG) {
  io::Recording r = swing();
  for (auto& row : r.rows) {
    row[1].acc_mps2 = {0.02, -0.01, 0.03};
  }
  const std::string e = error_of(r);
  EXPECT_NE(e.find("IMU B"), std::string::npos) << e;
  EXPECT_NE(e.find("gravity removed"), std::string::npos) << e;
}

TEST(InputChecks, RateInDegreesPerSecond) {
  io::Recording r = swing();
  for (auto& row : r.rows) {
    for (double& v : row[2].gyr_rad_s) {
      v *= 57.2957795;
    }
  }
  EXPECT_NE(error_of(r).find("IMU C: 5 % of the samples"), std::string::npos) << error_of(r);
}

TEST(InputChecks, TimeAndNonFiniteValuesNameTheSample) {
  io::Recording r = swing();
  r.t_s[10] = r.t_s[8];
  EXPECT_NE(error_of(r).find("sample 11: time goes backwards"), std::string::npos) << error_of(r);
  r = swing();
  r.t_s[10] = r.t_s[9];
  EXPECT_NE(error_of(r).find("sample 11: time does not advance"), std::string::npos) << error_of(r);
  r = swing();
  r.rows[42][1].gyr_rad_s[2] = std::nan("");
  EXPECT_NE(error_of(r).find("sample 43 (t 0.420 s): IMU B has a NaN or Inf"), std::string::npos) << error_of(r);
  r = swing();
  r.has_quat = {true, true, true};
  r.rows[7][0].quat_wxyz[0] = INFINITY;
  EXPECT_NE(error_of(r).find("sample 8"), std::string::npos) << error_of(r);
}

TEST(InputChecks, EmptyAndOverlongWindows) {
  EXPECT_EQ(error_of(io::Recording{}), "the window is empty");
  EXPECT_EQ(error_of(swing(180001, 100.0)), "") << "exactly 1800 s is still a window";
  EXPECT_NE(error_of(swing(180102, 100.0)).find("longer than the 1800 s"), std::string::npos);
}

TEST(InputChecks, ThePipelineRefusesWhatTheCheckRefuses) {
  io::Recording r = swing();
  r.rows[500][0].acc_mps2[1] = INFINITY;
  const auto w = to_frames<double>(r);
  ASSERT_FALSE(w.has_value());
  EXPECT_EQ(w.error(), error_of(r));
}

}  // namespace
}  // namespace legcal::host
