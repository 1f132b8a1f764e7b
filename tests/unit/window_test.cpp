// The hub's streaming, packed calibration window against the host's batch preprocessing of the same samples.
#include "legcal/calib/window.hpp"

#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/host/calibration.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal {
namespace {

using Window = calib::WindowBuilder<double, 2000>;

host::FrameWindow<double> simulated(int type, unsigned seed) {
  sim::SimConfig c;
  c.motion_type = type;
  c.seed = seed;
  c.duration_s = 30.0;
  c.noise = sim::consumer_mems(100.0);
  const auto out = sim::simulate(c);
  auto w = host::to_frames<double>(out.rec);
  EXPECT_TRUE(w.has_value());
  return *w;
}

calib::PreprocessOptions<double> at_20_hz() {
  calib::PreprocessOptions<double> o;
  o.output_rate_hz = 20.0;
  return o;
}

std::vector<KinFrame<double>> batch(const host::FrameWindow<double>& w, const calib::PreprocessOptions<double>& o) {
  std::vector<KinFrame<double>> out(w.frames.size());
  const auto n = calib::preprocess<double>(Span<const KinFrame<double>>(w.frames.data(), w.frames.size()), w.rate_hz,
                                           o, Span<KinFrame<double>>(out.data(), out.size()));
  EXPECT_TRUE(n.has_value());
  out.resize(n ? *n : 0);
  return out;
}

TEST(Window, StreamingFramesAreTheBatchFramesUpToTheFixedPointSteps) {
  const auto w = simulated(2, 3);
  for (const double rate : {20.0, 0.0}) {
    calib::PreprocessOptions<double> o;
    o.output_rate_hz = rate;
    const auto ref = batch(w, o);
    auto win = std::make_unique<Window>();
    ASSERT_TRUE(win->configure(w.rate_hz, o).has_value());
    for (const auto& f : w.frames) {
      if (!win->push(f)) {
        break;
      }
    }
    const std::size_t n = std::min(ref.size(), Window::capacity());
    ASSERT_EQ(win->size(), n) << "rate " << rate;
    EXPECT_EQ(win->samples_for(n) <= w.frames.size(), true);
    const FrameView<double> view = win->frames();
    double worst_acc = 0.0;
    double worst_gyr = 0.0;
    double worst_alpha = 0.0;
    double worst_q = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const KinFrame<double> got = view[i];
      for (std::size_t s = 0; s < kImuCount; ++s) {
        worst_acc = std::max(worst_acc, (got.imu[s].acc_mps2 - ref[i].imu[s].acc_mps2).cwiseAbs().maxCoeff());
        worst_gyr = std::max(worst_gyr, (got.imu[s].gyr_rad_s - ref[i].imu[s].gyr_rad_s).cwiseAbs().maxCoeff());
        worst_alpha =
            std::max(worst_alpha, (got.imu[s].alpha_rad_s2 - ref[i].imu[s].alpha_rad_s2).cwiseAbs().maxCoeff());
        worst_q = std::max(worst_q, got.imu[s].q_gs.angularDistance(ref[i].imu[s].q_gs));
      }
    }
    // Half a step of rounding, plus a little for the different summation order.
    EXPECT_LE(worst_acc, 0.5 * calib::kPackedAccStep_mps2 + 1e-9);
    EXPECT_LE(worst_gyr, 0.5 * calib::kPackedGyrStep_rad_s + 1e-9);
    EXPECT_LE(worst_alpha, 0.5 * calib::kPackedAlphaStep_rad_s2 + 1e-9);
    EXPECT_LT(worst_q, 4.0 * calib::kPackedQuatStep);
    EXPECT_EQ(win->clipped_values(), 0U);
  }
}

TEST(Window, SolverOnThePackedWindowMatchesTheBatchPipelineWithinATenthOfAMillimetre) {
  const auto w = simulated(1, 2);
  const auto o = at_20_hz();
  const auto ref_frames = batch(w, o);
  auto win = std::make_unique<calib::WindowBuilder<double, 600>>();
  ASSERT_TRUE(win->configure(w.rate_hz, o).has_value());
  for (const auto& f : w.frames) {
    win->push(f);
  }
  // 30 s at 100 Hz: (3000 - 117) / 5 + 1 = 577 frames of the 600 the hub's window holds.
  ASSERT_EQ(win->size(), 577U);
  calib::CalibOptions<double> co;
  const auto ref = calib::calibrate<double>(
      Span<const KinFrame<double>>(ref_frames.data(), win->size()), 20.0, true, co);
  const auto got = calib::calibrate<double>(win->frames(), 20.0, true, co);
  ASSERT_TRUE(ref.ok());
  ASSERT_TRUE(got.ok());
  // The fixed-point steps are the only difference here (both in double): 58 um worst component on this window.
  EXPECT_LT((ref.lever.stacked() - got.lever.stacked()).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(Window, FullWindowRefusesSamplesAndRestartKeepsTheConfiguration) {
  const auto w = simulated(1, 4);
  calib::WindowBuilder<double, 10> win;
  EXPECT_FALSE(win.push(w.frames[0])) << "not configured";
  ASSERT_TRUE(win.configure(w.rate_hz, at_20_hz()).has_value());
  std::size_t used = 0;
  while (used < w.frames.size() && win.push(w.frames[used])) {
    ++used;
  }
  EXPECT_TRUE(win.full());
  EXPECT_EQ(used, win.samples_for(10));
  win.restart();
  EXPECT_EQ(win.size(), 0U);
  EXPECT_TRUE(win.push(w.frames[0]));
}

TEST(Window, ConfigurationErrorsAreValues) {
  calib::WindowBuilder<float, 10, 8, 50> win;
  calib::PreprocessOptions<float> o;
  o.output_rate_hz = 30.0F;
  EXPECT_EQ(win.configure(100.0F, o).error(), calib::PreprocessError::kBadRate);
  o.output_rate_hz = 10.0F;  // 10 taps per step would need 100 half-taps
  EXPECT_EQ(win.configure(100.0F, o).error(), calib::PreprocessError::kBadFilter);
  o.output_rate_hz = 20.0F;
  o.differentiator = calib::Differentiator::kFivePoint;
  EXPECT_EQ(win.configure(100.0F, o).error(), calib::PreprocessError::kBadFilter);
  o.differentiator = calib::Differentiator::kSavitzkyGolay;
  EXPECT_TRUE(win.configure(100.0F, o).has_value());
  EXPECT_FLOAT_EQ(win.output_rate_hz(), 20.0F);
}

TEST(Window, PackingSaturatesAndCountsAndQuaternionSignIsCanonical) {
  KinFrame<double> f;
  f.imu[0].acc_mps2 = Vec3<double>(200.0, -200.0, 1.0);  // beyond +-163.8
  f.imu[1].alpha_rad_s2 = Vec3<double>(0.0, 400.0, 0.0);
  f.imu[2].q_gs = Quat<double>(-0.5, 0.5, -0.5, 0.5);
  calib::PackedFrame p;
  EXPECT_EQ(calib::pack(f, &p), 2U);
  EXPECT_EQ(p.imu[0].acc[0], 32767);
  EXPECT_EQ(p.imu[0].acc[1], -32767);
  EXPECT_EQ(p.imu[0].acc[2], 200);  // 1 / 0.005
  const KinFrame<double> u = calib::unpack<double>(p);
  EXPECT_GT(u.imu[2].q_gs.w(), 0.0);
  EXPECT_LT(u.imu[2].q_gs.angularDistance(f.imu[2].q_gs), 1e-4);
}

TEST(FrameView, ContiguousViewReturnsTheFramesAndIterates) {
  std::vector<KinFrame<double>> v(3);
  v[1].imu[2].acc_mps2 = Vec3<double>(1.0, 2.0, 3.0);
  const FrameView<double> view(Span<const KinFrame<double>>(v.data(), v.size()));
  EXPECT_EQ(view.size(), 3U);
  EXPECT_EQ(view[1].imu[2].acc_mps2, v[1].imu[2].acc_mps2);
  std::size_t n = 0;
  for (const KinFrame<double>& f : view) {
    EXPECT_EQ(f.imu[2].acc_mps2, v[n].imu[2].acc_mps2);
    ++n;
  }
  EXPECT_EQ(n, 3U);
}

}  // namespace
}  // namespace legcal
