// The preprocessing chosen from the recording (host/adapt.hpp): the window criterion, the time-offset search, the
// impact detector and the window problems, on short simulated windows.
#include "legcal/host/adapt.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/host/calibration.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal {
namespace {

sim::SimConfig walk(std::uint64_t seed, double duration_s) {
  sim::SimConfig c;
  c.motion = sim::Motion::kWalk;
  c.seed = seed;
  c.duration_s = duration_s;
  return c;
}

std::vector<KinFrame<double>> frames_of(const io::Recording& rec) {
  auto w = host::to_frames<double>(rec);
  EXPECT_TRUE(w.has_value());
  return w ? w->frames : std::vector<KinFrame<double>>{};
}

host::AdaptOptions window_only() {
  host::AdaptOptions o;
  o.estimate_time_offsets = false;
  return o;
}

// Exact rigid kinematics: every bit of the signal is model-consistent, so the shortest windows predict best.
TEST(AdaptWindow, CleanWalkingGetsAShortWindow) {
  const sim::SimOutput s = sim::simulate(walk(3, 12.0));
  std::vector<KinFrame<double>> f = frames_of(s.rec);
  host::PreprocessReport rep;
  const auto po = host::adapt_preprocessing(&f, 100.0, true, calib::PreprocessOptions<double>{}, window_only(), &rep);
  EXPECT_EQ(rep.window_criterion, "block_cv_matched_lowpass");
  EXPECT_LE(po.sg_window_s, 0.1);
  EXPECT_EQ(rep.window_s, po.sg_window_s);
  ASSERT_GE(rep.scores.size(), 5U);
  // The score rises with the window once smoothing removes real motion.
  EXPECT_LT(rep.scores.front().score_mps2_sq, rep.scores.back().score_mps2_sq);
}

// Gyro noise enters the model through w and alpha (errors in variables): the criterion trades it off with a
// longer window.
TEST(AdaptWindow, NoisyGyroGetsALongerWindow) {
  sim::SimConfig c = walk(3, 12.0);
  const sim::SimOutput clean = sim::simulate(c);
  c.noise.gyr_noise_rad_s = 0.05;
  const sim::SimOutput noisy = sim::simulate(c);
  double chosen[2] = {0.0, 0.0};
  for (int k = 0; k < 2; ++k) {
    std::vector<KinFrame<double>> f = frames_of(k == 0 ? clean.rec : noisy.rec);
    host::PreprocessReport rep;
    chosen[k] =
        host::adapt_preprocessing(&f, 100.0, true, calib::PreprocessOptions<double>{}, window_only(), &rep).sg_window_s;
  }
  EXPECT_GT(chosen[1], chosen[0]);
}

TEST(AdaptWindow, WithoutOrientationsTheGivenWindowStays) {
  const sim::SimOutput s = sim::simulate(walk(3, 8.0));
  std::vector<KinFrame<double>> f = frames_of(s.rec);
  host::PreprocessReport rep;
  calib::PreprocessOptions<double> base;
  base.sg_window_s = 0.2;
  const auto po = host::adapt_preprocessing(&f, 100.0, false, base, host::AdaptOptions{}, &rep);
  EXPECT_EQ(po.sg_window_s, 0.2);
  EXPECT_EQ(rep.window_criterion, "fixed");
  EXPECT_FALSE(rep.window_note.empty());
  EXPECT_FALSE(rep.offset_a.estimated);
}

// C's samples delayed by 8 ms against A and B: the search finds the shift that undoes it, A stays.
TEST(AdaptOffsets, FindsAKnownDelay) {
  const sim::SimOutput s = sim::simulate(walk(5, 12.0));
  std::vector<KinFrame<double>> f = frames_of(s.rec);
  host::shift_imu_samples(&f, index(ImuId::kC), -0.008, 100.0);  // C now shows the past: late by 8 ms
  host::AdaptOptions o;
  o.choose_window = false;
  host::PreprocessReport rep;
  calib::PreprocessOptions<double> base;
  base.sg_window_s = 0.05;
  (void)host::adapt_preprocessing(&f, 100.0, true, base, o, &rep);
  ASSERT_TRUE(rep.offset_c.estimated);
  EXPECT_FALSE(rep.offset_c.at_bound);
  EXPECT_NEAR(rep.offset_c.offset_s, 0.008, 0.001);
  EXPECT_NEAR(rep.offset_a.offset_s, 0.0, 0.001);
  EXPECT_LT(rep.offset_c.cost_best, 0.5 * rep.offset_c.cost_zero);
}

TEST(AdaptOffsets, ShiftIsLinearInterpolationAndHoldsTheEdges) {
  std::vector<KinFrame<double>> f(5);
  for (std::size_t i = 0; i < f.size(); ++i) {
    f[i].imu[0].acc_mps2 = Vec3<double>(static_cast<double>(i), 0.0, 0.0);
  }
  host::shift_imu_samples(&f, 0, 0.25 / 100.0, 100.0);
  EXPECT_NEAR(f[1].imu[0].acc_mps2.x(), 1.25, 1e-12);
  EXPECT_NEAR(f[4].imu[0].acc_mps2.x(), 4.0, 1e-12);  // held at the last sample
  EXPECT_EQ(f[1].imu[1].acc_mps2.x(), 0.0);           // other IMUs untouched
}

TEST(AdaptImpacts, FlagsASpikeAndNothingElse) {
  const sim::SimOutput s = sim::simulate(walk(7, 6.0));
  std::vector<KinFrame<double>> f = frames_of(s.rec);
  host::AdaptOptions o;
  double thr = 0.0;
  const std::vector<bool> none = host::detect_impacts(f, 100.0, o, &thr);
  std::size_t flagged = 0;
  for (const bool b : none) {
    flagged += b ? 1 : 0;
  }
  EXPECT_EQ(flagged, 0U);                                  // smooth simulated gait without the impact artefact
  f[300].imu[2].acc_mps2 += Vec3<double>(0.0, 0.0, 40.0);  // a 4 g heel strike on the shank, one sample
  const std::vector<bool> one = host::detect_impacts(f, 100.0, o, &thr);
  EXPECT_TRUE(one[299] || one[300] || one[301]);
  EXPECT_GT(thr, 0.0);
}

TEST(AdaptWindowProblems, TooShortAndTooSlowAreStatusesNotErrors) {
  sim::SimConfig c = walk(9, 3.0);
  const sim::SimOutput s = sim::simulate(c);
  const auto r = host::run_pipeline<double>(s.rec, host::PipelineOptions<double>{});
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->window_problem, host::WindowProblem::kTooShort);
  EXPECT_FALSE(r->result.ok());
  EXPECT_EQ(host::result_to_json(*r, host::PipelineOptions<double>{})["status"], "too_short");

  sim::SimConfig slow = walk(9, 12.0);
  slow.rate_hz = 20.0;
  const sim::SimOutput s20 = sim::simulate(slow);
  const auto r20 = host::run_pipeline<double>(s20.rec, host::PipelineOptions<double>{});
  ASSERT_TRUE(r20.has_value());
  EXPECT_EQ(r20->window_problem, host::WindowProblem::kRateTooLow);
  EXPECT_FALSE(r20->window_problem_message.empty());
}

}  // namespace
}  // namespace legcal
