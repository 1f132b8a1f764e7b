// The relative-heading search of `legcal-lab eval --real` (tools/eval real_heading): on a noise-free simulated window
// whose thigh and shank orientations were turned about the vertical, it finds the turns that undo them, the
// residual of (13) there is that of the untouched window, and the lever arms are the simulator's.
#include "legcal/eval/real_heading.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "legcal/calib/preprocess.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::vector<KinFrame<double>> frames_of(const io::Recording& rec) {
  auto w = host::to_frames<double>(rec);
  EXPECT_TRUE(w.has_value());
  std::vector<KinFrame<double>> pre(w->frames.size());
  const auto n = calib::preprocess<double>(Span<const KinFrame<double>>(w->frames.data(), w->frames.size()), w->rate_hz,
                                           calib::PreprocessOptions<double>(), Span<KinFrame<double>>(pre));
  EXPECT_TRUE(n.has_value());
  pre.resize(*n);
  return pre;
}

void turn(io::Recording* rec, std::size_t imu, double deg) {
  const Eigen::Quaterniond r(Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitZ()));
  for (auto& row : rec->rows) {
    auto& q = row[imu].quat_wxyz;
    const Eigen::Quaterniond p = r * Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    q = {p.w(), p.x(), p.y(), p.z()};
  }
}

TEST(RealHeading, FindsTheTurnsThatUndoAHeadingErrorPerJoint) {
  sim::SimConfig c;
  c.motion_type = 0;
  c.seed = 5;
  c.duration_s = 20.0;
  const sim::SimOutput out = sim::simulate(c);
  io::Recording rec = out.rec;
  turn(&rec, 1, 20.0);   // B
  turn(&rec, 2, -35.0);  // C
  const auto frames = frames_of(rec);
  const auto clean = frames_of(out.rec);
  using eval::real::JointPair;
  const auto hip = eval::real::accumulate_heading_form(frames, JointPair::kHip, 0, frames.size());
  const auto knee = eval::real::accumulate_heading_form(frames, JointPair::kKnee, 0, frames.size());
  const auto hs = eval::real::search_heading(hip);
  const auto ks = eval::real::search_heading(knee);
  // Hip: B turned back by -20 deg. Knee: C turned so that it has B's turn again: -35 + 55 = 20.
  EXPECT_NEAR(hs.psi_deg, -20.0, 0.2);
  EXPECT_NEAR(ks.psi_deg, 55.0, 0.2);
  const auto hip_clean =
      eval::real::search_heading(eval::real::accumulate_heading_form(clean, JointPair::kHip, 0, clean.size()));
  EXPECT_NEAR(hip_clean.psi_deg, 0.0, 0.2);
  EXPECT_NEAR(hs.rms_best, hip_clean.rms0, 1e-3);
  EXPECT_GT(hs.rms0, 3.0 * hs.rms_best);
  EXPECT_GT(ks.rms0, 3.0 * ks.rms_best);
  // The hip lever arms at the best heading are the simulator's (the closed form on smoothed noise-free data).
  const auto x = eval::real::heading_solution(hip, hs.psi_deg * kDeg);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(x(i), out.truth.l_mA[static_cast<std::size_t>(i)], 0.005);
    EXPECT_NEAR(x(3 + i), out.truth.l_mB[static_cast<std::size_t>(i)], 0.005);
  }
}

TEST(RealHeading, AShiftedImuRaisesTheResidualAndShiftingBackRestoresIt) {
  sim::SimConfig c;
  c.motion_type = 0;
  c.seed = 6;
  c.duration_s = 12.0;
  const sim::SimOutput out = sim::simulate(c);
  const auto frames = frames_of(out.rec);
  const double rate = 100.0;
  using eval::real::JointPair;
  auto rms = [](const std::vector<KinFrame<double>>& f) {
    return std::sqrt(
        eval::real::heading_cost(eval::real::accumulate_heading_form(f, JointPair::kHip, 0, f.size()), 0.0) /
        (3.0 * static_cast<double>(f.size())));
  };
  const auto same = eval::real::shift_imu(frames, 1, 0.0, rate, 8);
  const auto late = eval::real::shift_imu(frames, 1, 0.03, rate, 8);
  ASSERT_EQ(same.size(), frames.size() - 16);
  EXPECT_GT(rms(late), 5.0 * rms(same));
  const auto back = eval::real::shift_imu(late, 1, -0.03, rate, 4);
  const auto same_back = eval::real::shift_imu(same, 1, 0.0, rate, 4);
  EXPECT_LT(rms(back), 2.0 * rms(same_back) + 0.01);
}

}  // namespace
}  // namespace legcal
