// The whole calibration pipeline against the simulator's exact kinematics.
#include "legcal/host/calibration.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/sim/presets.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal {
namespace {

using calib::Method;

Vec3<double> v(const std::array<double, 3>& a) {
  return Vec3<double>(a[0], a[1], a[2]);
}

struct Errors {
  double hip_m = 0.0;        ///< worst of |l_mA - truth|, |l_mB - truth|
  double knee_perp_m = 0.0;  ///< worst knee vector error perpendicular to the true axis
  double knee_3d_m = 0.0;    ///< worst knee vector error in 3-D (meaningful under the convention)
};

template <typename S>
Errors errors(const calib::CalibResult<S>& r, const sim::Truth& t) {
  const LeverArms<double> l{r.lever.l_ma_m.template cast<double>(), r.lever.l_mb_m.template cast<double>(),
                            r.lever.l_nb_m.template cast<double>(), r.lever.l_nc_m.template cast<double>()};
  Errors e;
  e.hip_m = std::max((l.l_ma_m - v(t.l_mA)).norm(), (l.l_mb_m - v(t.l_mB)).norm());
  const Vec3<double> eb = l.l_nb_m - v(t.l_nB);
  const Vec3<double> ec = l.l_nc_m - v(t.l_nC);
  const Vec3<double> ab = v(t.knee_axis_B);
  const Vec3<double> ac = v(t.knee_axis_C);
  e.knee_perp_m = std::max((eb - eb.dot(ab) * ab).norm(), (ec - ec.dot(ac) * ac).norm());
  e.knee_3d_m = std::max(eb.norm(), ec.norm());
  return e;
}

class NoiseFree : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim::SimConfig c;
    c.motion_type = 0;
    c.seed = 11;
    c.duration_s = 30.0;
    out_ = new sim::SimOutput(sim::simulate(c));
  }
  static void TearDownTestSuite() {
    delete out_;
    out_ = nullptr;
  }
  static sim::SimOutput* out_;
};
sim::SimOutput* NoiseFree::out_ = nullptr;

template <typename S>
host::PipelineOptions<S> five_point(Method m) {
  host::PipelineOptions<S> o;
  o.preprocess.differentiator = calib::Differentiator::kFivePoint;
  o.preprocess.smooth_signals = false;
  o.calib.method = m;
  return o;
}

const Method kAllMethods[] = {Method::kSeel, Method::kSeelCorrected, Method::kRelative, Method::kCoupled,
                              Method::kAuto};

TEST_F(NoiseFree, EveryMethodBelowATenthOfAMillimetreInDouble) {
  for (const Method m : kAllMethods) {
    const auto r = host::run_pipeline<double>(out_->rec, five_point<double>(m));
    ASSERT_TRUE(r.has_value()) << r.error();
    EXPECT_EQ(r->result.status, calib::CalibStatus::kOk)
        << calib::to_string(m) << ": " << calib::to_string(r->result.status);
    const Errors e = errors(r->result, out_->truth);
    EXPECT_LT(e.hip_m, 1e-4) << calib::to_string(m);
    EXPECT_LT(e.knee_3d_m, 1e-4) << calib::to_string(m);
  }
}

TEST_F(NoiseFree, EveryMethodBelowOneMillimetreInFloat) {
  for (const Method m : kAllMethods) {
    const auto r = host::run_pipeline<float>(out_->rec, five_point<float>(m));
    ASSERT_TRUE(r.has_value()) << r.error();
    EXPECT_TRUE(calib::CalibStatus::kOk == r->result.status)
        << calib::to_string(m) << ": " << calib::to_string(r->result.status) << ", solver "
        << solver::to_string(r->result.solver_status) << " after " << r->result.iterations << " iterations";
    const Errors e = errors(r->result, out_->truth);
    EXPECT_LT(e.hip_m, 1e-3) << calib::to_string(m);
    EXPECT_LT(e.knee_3d_m, 1e-3) << calib::to_string(m);
  }
}

TEST_F(NoiseFree, DefaultPipelineWithSmoothingBelowOneMillimetre) {
  const auto r = host::run_pipeline<double>(out_->rec, host::PipelineOptions<double>());
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_EQ(r->result.method, Method::kAuto);
  EXPECT_TRUE(r->result.ok()) << calib::to_string(r->result.status);
  const Errors e = errors(r->result, out_->truth);
  EXPECT_LT(e.hip_m, 1e-3);
  EXPECT_LT(e.knee_3d_m, 1e-3);
}

TEST_F(NoiseFree, JointAxesAreEstimatedWithConsistentSigns) {
  const auto r = host::run_pipeline<double>(out_->rec, five_point<double>(Method::kRelative));
  ASSERT_TRUE(r.has_value()) << r.error();
  const double kHalfDegree = std::cos(0.5 * M_PI / 180.0);
  // The overall sign is a convention; the sign between B and C is not.
  const double sb = r->result.knee_axis_b.dot(v(out_->truth.knee_axis_B));
  const double sc = r->result.knee_axis_c.dot(v(out_->truth.knee_axis_C));
  EXPECT_GT(std::abs(sb), kHalfDegree);
  EXPECT_GT(std::abs(sc), kHalfDegree);
  EXPECT_GT(sb * sc, 0.0);
  EXPECT_TRUE(r->result.knee_is_hinge);
  EXPECT_GT(r->result.knee_hinge_fraction, 0.99);
}

TEST_F(NoiseFree, SeelNeedsNoOrientationButRelativeDoes) {
  io::Recording rec = out_->rec;
  rec.has_quat = {false, false, false};
  auto o = five_point<double>(Method::kSeel);
  o.fuse_missing_orientation = false;  // the recording has mag: do not let the pipeline compute orientations
  const auto seel = host::run_pipeline<double>(rec, o);
  ASSERT_TRUE(seel.has_value());
  EXPECT_TRUE(seel->result.ok()) << calib::to_string(seel->result.status);
  EXPECT_LT(errors(seel->result, out_->truth).hip_m, 1e-4);
  EXPECT_LT(errors(seel->result, out_->truth).knee_perp_m, 1e-4);
  o.calib.method = Method::kRelative;
  const auto rel = host::run_pipeline<double>(rec, o);
  ASSERT_TRUE(rel.has_value());
  EXPECT_EQ(rel->result.status, calib::CalibStatus::kNeedsOrientation);
}

TEST_F(NoiseFree, SmoothedOrientationsReplaceTheRecordingsOnRequest9DAnd6D) {
  // The thigh's recorded orientation tilted 10 deg: used as given it biases the relative method; smoothed from the
  // raw data (9D) the recording's orientations are not read at all, and without mag (6D) only their heading is.
  io::Recording rec = out_->rec;
  const Quat<double> wrong(Eigen::AngleAxisd(10.0 / 57.29577951308232, Vec3<double>(1.0, 1.0, 0.0).normalized()));
  for (auto& row : rec.rows) {
    auto& r = row[1];
    const Quat<double> q = wrong * Quat<double>(r.quat_wxyz[0], r.quat_wxyz[1], r.quat_wxyz[2], r.quat_wxyz[3]);
    r.quat_wxyz = {q.w(), q.x(), q.y(), q.z()};
  }
  auto o = five_point<double>(Method::kRelative);
  o.orientation = host::OrientationSource::kRecording;
  const auto given = host::run_pipeline<double>(rec, o);
  ASSERT_TRUE(given.has_value()) << given.error();
  EXPECT_STREQ(given->orientation_source, "recording");
  o.orientation = host::OrientationSource::kSmoothed;
  const auto smoothed = host::run_pipeline<double>(rec, o);
  ASSERT_TRUE(smoothed.has_value()) << smoothed.error();
  EXPECT_STREQ(smoothed->orientation_source, "smoothed_9d");
  EXPECT_TRUE(smoothed->result.ok()) << calib::to_string(smoothed->result.status);
  EXPECT_LT(errors(smoothed->result, out_->truth).hip_m, 0.5 * errors(given->result, out_->truth).hip_m);
  EXPECT_LT(errors(smoothed->result, out_->truth).hip_m, 0.01);
  rec.has_mag = {false, false, false};
  const auto six = host::run_pipeline<double>(rec, o);
  ASSERT_TRUE(six.has_value()) << six.error();
  EXPECT_STREQ(six->orientation_source, "smoothed_6d");
  EXPECT_TRUE(six->result.lever.stacked().allFinite());
}

TEST_F(NoiseFree, RelativeRunsOnFusedOrientationsWhenTheRecordingHasNone) {
  io::Recording rec = out_->rec;
  rec.has_quat = {false, false, false};
  auto o = five_point<double>(Method::kRelative);
  const auto rel = host::run_pipeline<double>(rec, o);
  ASSERT_TRUE(rel.has_value());
  EXPECT_TRUE(rel->orientation_fused);
  EXPECT_NE(rel->result.status, calib::CalibStatus::kNeedsOrientation);
  EXPECT_TRUE(rel->result.lever.stacked().allFinite());
  rec.has_mag = {true, false, true};  // 6D headings would not share a frame: no fusion, the old answer
  const auto no_mag = host::run_pipeline<double>(rec, o);
  ASSERT_TRUE(no_mag.has_value());
  EXPECT_FALSE(no_mag->orientation_fused);
  EXPECT_EQ(no_mag->result.status, calib::CalibStatus::kNeedsOrientation);
}

TEST_F(NoiseFree, UncorrectedSeelLeavesTheAlongAxisPartWhereTheSolverPutIt) {
  auto o = five_point<double>(Method::kSeel);
  o.calib.apply_hinge_convention = false;
  const auto raw = host::run_pipeline<double>(out_->rec, o);
  ASSERT_TRUE(raw.has_value());
  EXPECT_FALSE(raw->result.hinge_convention_applied);
  const Errors e = errors(raw->result, out_->truth);
  // Perpendicular part is still right: the hinge only hides the along-axis part.
  EXPECT_LT(e.knee_perp_m, 1e-4);
}

TEST_F(NoiseFree, ResultIsDeterministic) {
  const auto a = host::run_pipeline<double>(out_->rec, host::PipelineOptions<double>());
  const auto b = host::run_pipeline<double>(out_->rec, host::PipelineOptions<double>());
  ASSERT_TRUE(a.has_value() && b.has_value());
  EXPECT_EQ(a->result.lever.stacked(), b->result.lever.stacked());
}

TEST(Calibration, StandingStillIsInsufficientExcitationNotOk) {
  sim::SimConfig c;
  c.duration_s = 20.0;
  auto out = sim::simulate(c);
  // Freeze every IMU at its first sample's orientation and specific force, with zero rotation.
  for (auto& row : out.rec.rows) {
    row = out.rec.rows.front();
    for (auto& imu : row) {
      imu.gyr_rad_s = {0.0, 0.0, 0.0};
    }
  }
  host::PipelineOptions<double> o;
  o.calib.method = Method::kRelative;
  o.calib.knee_axis_b = {true, v(out.truth.knee_axis_B)};
  o.calib.knee_axis_c = {true, v(out.truth.knee_axis_C)};
  o.calib.hip_axis_b = {true, v(out.truth.hip_axis_B)};
  const auto r = host::run_pipeline<double>(out.rec, o);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->result.status, calib::CalibStatus::kInsufficientExcitation);
  EXPECT_EQ(r->result.excitation_hip, 0.0);
  EXPECT_TRUE(r->result.lever.stacked().allFinite());
  // Without given axes there is nothing to estimate them from.
  o.calib.knee_axis_b.given = o.calib.knee_axis_c.given = false;
  const auto r2 = host::run_pipeline<double>(out.rec, o);
  ASSERT_TRUE(r2.has_value());
  EXPECT_EQ(r2->result.status, calib::CalibStatus::kAxisEstimationFailed);
}

TEST(Calibration, NonFiniteAndTooShortWindowsAreRejected) {
  sim::SimConfig c;
  c.duration_s = 10.0;
  auto out = sim::simulate(c);
  out.rec.rows[300][1].gyr_rad_s[2] = std::numeric_limits<double>::quiet_NaN();
  // Refused before any filtering (host::check_recording), naming the sample and the IMU.
  const auto r = host::run_pipeline<double>(out.rec, host::PipelineOptions<double>());
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("sample 301"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("IMU B has a NaN or Inf"), std::string::npos) << r.error();

  sim::SimConfig s;
  s.duration_s = 0.5;
  const auto short_out = sim::simulate(s);
  const auto r2 = host::run_pipeline<double>(short_out.rec, host::PipelineOptions<double>());
  ASSERT_TRUE(r2.has_value());
  EXPECT_EQ(r2->result.status, calib::CalibStatus::kTooFewSamples);
}

// Behind the pipeline's check the solver keeps its own: frames handed to calibrate() directly (the hub's
// recalibration does) with a NaN anywhere get kNonFiniteInput, not a NaN result.
TEST(Calibration, TheSolverRefusesANonFiniteFrameWithItsOwnStatus) {
  sim::SimConfig c;
  c.duration_s = 10.0;
  const auto out = sim::simulate(c);
  const auto window = host::to_frames<double>(out.rec);
  ASSERT_TRUE(window.has_value());
  std::vector<KinFrame<double>> frames = window->frames;
  const auto solve = [&] {
    return calib::calibrate<double>(Span<const KinFrame<double>>(frames.data(), frames.size()), window->rate_hz,
                                    window->has_orientation, calib::CalibOptions<double>());
  };
  EXPECT_NE(solve().status, calib::CalibStatus::kNonFiniteInput);
  frames[300].imu[2].alpha_rad_s2[1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(solve().status, calib::CalibStatus::kNonFiniteInput);
  frames[300].imu[2].alpha_rad_s2[1] = 0.0;
  frames[500].imu[0].acc_mps2[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solve().status, calib::CalibStatus::kNonFiniteInput);
}

TEST(Calibration, MissingImuAndIrregularTimeAreInputErrors) {
  sim::SimConfig c;
  c.duration_s = 5.0;
  auto out = sim::simulate(c);
  io::Recording no_c = out.rec;
  no_c.has_imu[2] = false;
  const auto r = host::run_pipeline<double>(no_c, host::PipelineOptions<double>());
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("no IMU C"), std::string::npos);
  io::Recording gap = out.rec;
  for (std::size_t i = 200; i < gap.t_s.size(); ++i) {
    gap.t_s[i] += 0.05;  // a 50 ms hole
  }
  const auto r2 = host::run_pipeline<double>(gap, host::PipelineOptions<double>());
  ASSERT_FALSE(r2.has_value());
  EXPECT_NE(r2.error().find("non-uniform"), std::string::npos);
}

// White noise only (the noise the reported sigmas model): the same window at two noise levels. Halving the noise
// must shrink every component's 1-sigma, and the sum of the sigmas by about as much as measured (0.64: the residual
// the sigmas scale with holds the smoothing's bias as well as the noise). The sigmas do not cover the error here:
// the errors, 0.03-0.7 mm, are mostly that bias (0.4 mm on exact data) and stay when the noise halves.
TEST(Calibration, UncertaintyShrinksWhenTheNoiseDoes) {
  struct Run {
    Errors e;
    std::array<double, 12> std{};
    double excitation_hip = 0.0;
    double excitation_knee = 0.0;
  };
  auto run = [](double scale) {
    sim::SimConfig c;
    c.duration_s = 30.0;
    c.seed = 5;
    c.noise.gyr_noise_rad_s = 0.005 * scale;
    c.noise.acc_noise_mps2 = 0.05 * scale;
    const auto out = sim::simulate(c);
    const auto r = host::run_pipeline<double>(out.rec, host::PipelineOptions<double>());
    Run x;
    EXPECT_TRUE(r.has_value());
    if (!r.has_value()) {
      return x;
    }
    EXPECT_TRUE(r->result.ok()) << calib::to_string(r->result.status);
    x.e = errors(r->result, out.truth);
    for (std::size_t i = 0; i < 12; ++i) {
      x.std[i] = r->result.observability.std(static_cast<int>(i));
    }
    x.excitation_hip = r->result.excitation_hip;
    x.excitation_knee = r->result.excitation_knee;
    return x;
  };
  const Run full = run(1.0);
  const Run half = run(0.5);
  EXPECT_LT(full.e.hip_m, 5e-3);
  EXPECT_LT(full.e.knee_perp_m, 5e-3);
  EXPECT_GT(full.excitation_hip, 0.5);
  EXPECT_GT(full.excitation_knee, 0.5);
  double sum_full = 0.0;
  double sum_half = 0.0;
  for (std::size_t i = 0; i < 12; ++i) {
    EXPECT_GT(full.std[i], 0.0) << i;
    EXPECT_LT(full.std[i], 0.01) << i;
    EXPECT_LT(half.std[i], full.std[i]) << "component " << i << ": halving the noise did not shrink its 1-sigma";
    sum_full += full.std[i];
    sum_half += half.std[i];
  }
  std::printf("sum of the 1-sigmas, half noise / full noise: %.3f\n", sum_half / sum_full);
  EXPECT_LT(sum_half / sum_full, 0.77);  // measured 0.64; white noise alone would give 0.5
  EXPECT_GT(sum_half / sum_full, 0.45);
}

}  // namespace
}  // namespace legcal

namespace legcal {
namespace {

TEST(Calibration, HipFlexionAxisComesFromTheIsolationPhase) {
  sim::SimConfig c;
  c.motion_type = 1;  // paper type 1 starts with each DOF moved on its own
  c.seed = 4;
  c.duration_s = 40.0;
  const auto out = sim::simulate(c);
  ASSERT_FALSE(out.truth.isolation.empty());
  host::PipelineOptions<double> o;
  o.calib.method = calib::Method::kRelative;
  const auto r = host::run_pipeline<double>(out.rec, o);
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_TRUE(r->result.hip_axis_estimated);
  EXPECT_TRUE(r->result.hip_axis_from_isolation);
  const double cos_angle = r->result.hip_axis_b.dot(v(out.truth.hip_axis_B));
  EXPECT_GT(std::abs(cos_angle), std::cos(2.0 * M_PI / 180.0))
      << "angle " << std::acos(std::abs(cos_angle)) * 180 / M_PI;
  // Its sign follows the knee axis, so the axes' plane normal is well defined.
  EXPECT_GT(r->result.hip_axis_b.dot(r->result.knee_axis_b), 0.0);
}

}  // namespace
}  // namespace legcal

namespace legcal {
namespace {

/// A clean window with two sensor errors of known size put in by hand: a constant accelerometer bias on A and a
/// constant heading offset of C's orientation (a magnetic disturbance seen by one IMU).
struct InjectedErrors {
  sim::SimOutput out;
  Vec3<double> bias_a_mps2{0.08, -0.05, 0.06};
  double heading_c_deg = 3.0;
};

InjectedErrors injected_window() {
  InjectedErrors w;
  sim::SimConfig c;
  c.motion_type = 0;  // rich motion: the IMUs turn enough for their biases to separate from the rotation errors
  c.seed = 21;
  c.duration_s = 40.0;
  c.noise.gyr_noise_rad_s = 0.002;
  c.noise.acc_noise_mps2 = 0.02;
  w.out = sim::simulate(c);
  const Quat<double> yaw(Eigen::AngleAxisd(w.heading_c_deg * M_PI / 180.0, Vec3<double>::UnitZ()));
  for (auto& row : w.out.rec.rows) {
    for (int k = 0; k < 3; ++k) {
      row[0].acc_mps2[static_cast<std::size_t>(k)] += w.bias_a_mps2(k);
    }
    auto& q = row[2].quat_wxyz;
    const Quat<double> qc = yaw * Quat<double>(q[0], q[1], q[2], q[3]);
    q = {qc.w(), qc.x(), qc.y(), qc.z()};
  }
  return w;
}

TEST(Calibration, SensorErrorModelRecoversBiasAndHeadingOffsetAndTheLeverArms) {
  const InjectedErrors w = injected_window();
  host::PipelineOptions<double> with;
  host::PipelineOptions<double> without;
  without.calib.sensor_error_model = false;
  // The sensor-error model on its own: the relative-heading step (tested below) would take the offset first.
  with.calib.heading.mode = calib::HeadingMode::kOff;
  without.calib.heading.mode = calib::HeadingMode::kOff;
  const auto r1 = host::run_pipeline<double>(w.out.rec, with);
  const auto r0 = host::run_pipeline<double>(w.out.rec, without);
  ASSERT_TRUE(r1.has_value() && r0.has_value());
  ASSERT_TRUE(r1->result.ok()) << calib::to_string(r1->result.status);
  const Errors e1 = errors(r1->result, w.out.truth);
  const Errors e0 = errors(r0->result, w.out.truth);
  EXPECT_LT(e1.hip_m, 2e-3);
  EXPECT_LT(e1.knee_perp_m, 2e-3);
  // The plain model absorbs the errors into the lever arms.
  EXPECT_GT(std::max(e0.hip_m, e0.knee_perp_m), 2.0 * std::max(e1.hip_m, e1.knee_perp_m));
  // The biases themselves are not asserted: a bias along the flexion axes (shared by hip and knee when they flex
  // about parallel axes) and the bias of a segment that barely turns (the pelvis, against a tilt error) are only
  // weakly observable. What they do to the lever arms is absorbed either way, which is what is asserted above.
  EXPECT_NEAR(r1->result.knee_rotation_error_max_rad * 180.0 / M_PI, w.heading_c_deg, 0.5);
  EXPECT_LT(r1->result.hip_rotation_error_max_rad * 180.0 / M_PI, 0.5);  // A-B had no orientation error
}

TEST(Calibration, ThreeDofKneeFlexionAxisComesFromTheIsolationPhase) {
  sim::SimConfig c;
  c.motion_type = 2;  // 3-DOF knee, with the isolation phase at the start
  c.seed = 8;
  c.duration_s = 40.0;
  const auto out = sim::simulate(c);
  const auto r = host::run_pipeline<double>(out.rec, host::PipelineOptions<double>());
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_FALSE(r->result.knee_is_hinge);
  EXPECT_TRUE(r->result.knee_axis_from_isolation);
  const double cos_c = std::abs(r->result.knee_axis_c.dot(v(out.truth.knee_axis_C)));
  EXPECT_GT(cos_c, std::cos(2.0 * M_PI / 180.0)) << "angle " << std::acos(cos_c) * 180 / M_PI;
}

/// Rotates IMU s's orientation column about G's z by deg: a 6D filter's own heading zero, or a magnetic offset.
void turn_heading(io::Recording* rec, std::size_t s, double deg) {
  const Quat<double> yaw(Eigen::AngleAxisd(deg * M_PI / 180.0, Vec3<double>::UnitZ()));
  for (auto& row : rec->rows) {
    auto& q = row[s].quat_wxyz;
    const Quat<double> t = yaw * Quat<double>(q[0], q[1], q[2], q[3]);
    q = {t.w(), t.x(), t.y(), t.z()};
  }
}

sim::SimOutput low_noise_window(int type, std::uint64_t seed) {
  sim::SimConfig c;
  c.motion_type = type;
  c.seed = seed;
  c.duration_s = 30.0;
  c.noise.gyr_noise_rad_s = 0.002;
  c.noise.acc_noise_mps2 = 0.02;
  return sim::simulate(c);
}

TEST(RelativeHeading, IndependentHeadingsPerImuAreEstimatedAndCorrected) {
  sim::SimOutput out = low_noise_window(0, 4);
  turn_heading(&out.rec, 0, 70.0);    // A: its heading 70 deg off B's
  turn_heading(&out.rec, 2, -130.0);  // C: -130 deg
  host::PipelineOptions<double> o;
  const auto r = host::run_pipeline<double>(out.rec, o);
  ASSERT_TRUE(r.has_value()) << r.error();
  const auto& h = r->result.heading;
  ASSERT_TRUE(h.hip.estimated && h.knee.estimated);
  EXPECT_TRUE(h.hip.applied && h.knee.applied);
  // The correction turns A and C back onto B's heading.
  EXPECT_NEAR(h.hip.psi_rad * 180.0 / M_PI, -70.0, 1.0);
  EXPECT_NEAR(h.knee.psi_rad * 180.0 / M_PI, 130.0, 1.0);
  EXPECT_LT(h.knee.sigma_rad * 180.0 / M_PI, 1.0);
  EXPECT_TRUE(r->result.ok()) << calib::to_string(r->result.status);
  const Errors e = errors(r->result, out.truth);
  EXPECT_LT(e.hip_m, 3e-3);
  EXPECT_LT(e.knee_perp_m, 3e-3);
  // The same orientations used as given: the relative orientations are wrong by the offsets, and so are the arms.
  o.calib.heading.mode = calib::HeadingMode::kOff;
  const auto given = host::run_pipeline<double>(out.rec, o);
  ASSERT_TRUE(given.has_value());
  const Errors eg = errors(given->result, out.truth);
  EXPECT_GT(std::max(eg.hip_m, eg.knee_perp_m), 0.02);
}

TEST(RelativeHeading, OrientationsThatShareAHeadingKeepIt) {
  const sim::SimOutput out = low_noise_window(1, 6);  // true orientations: one heading for all three IMUs
  const auto r = host::run_pipeline<double>(out.rec, host::PipelineOptions<double>());
  ASSERT_TRUE(r.has_value()) << r.error();
  for (const auto* h : {&r->result.heading.hip, &r->result.heading.knee}) {
    EXPECT_TRUE(h->estimated);
    EXPECT_FALSE(h->applied) << h->psi_rad * 180.0 / M_PI << " +- " << h->sigma_rad * 180.0 / M_PI;
    EXPECT_LT(std::abs(h->psi_rad) * 180.0 / M_PI, 1.0);
  }
  EXPECT_TRUE(r->result.ok()) << calib::to_string(r->result.status);
}

TEST(RelativeHeading, OrientationsContradictingTheGyrosAreNotUsed) {
  sim::SimOutput out = low_noise_window(0, 4);
  // The inverse rotation (a global-to-sensor convention read as sensor-to-global): no heading repairs that.
  for (auto& row : out.rec.rows) {
    auto& q = row[1].quat_wxyz;
    q = {q[0], -q[1], -q[2], -q[3]};
  }
  const auto r = host::run_pipeline<double>(out.rec, host::PipelineOptions<double>());
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_EQ(r->result.status, calib::CalibStatus::kOrientationContradictsGyro);
  EXPECT_TRUE(r->result.orientation_fallback);
  EXPECT_EQ(r->result.method, Method::kSeelCorrected);
  EXPECT_GT(r->result.orientation_check.mismatch[1], 0.5);
  EXPECT_LT(r->result.orientation_check.mismatch[0], 0.1);
  EXPECT_LT(r->result.orientation_check.mismatch[2], 0.1);
  EXPECT_FALSE(r->result.heading.hip.estimated);  // nothing orientation-based ran
  // The orientation-free fallback's answer is still the right one; it is only not called ok.
  const Errors e = errors(r->result, out.truth);
  EXPECT_LT(e.hip_m, 5e-3);
  EXPECT_LT(e.knee_perp_m, 5e-3);
}

/// 10 s at 100 Hz of each IMU swinging 30 deg about its own x at exactly 1 Hz (the check's block length), its gyro
/// reading the true rate plus a constant consumer-MEMS bias (about 0.5 deg/s), its orientation the exact one, or the
/// inverse rotation (the other convention) when inverse is set.
std::vector<KinFrame<double>> swinging_at_one_hertz(bool inverse) {
  std::vector<KinFrame<double>> f(1000);
  const Vec3<double> bias_rad_s(0.006, -0.005, 0.004);
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double t = static_cast<double>(i) / 100.0;
    const double amp = 30.0 * M_PI / 180.0;
    const double w = 2.0 * M_PI;
    const double angle = amp * std::sin(w * t);
    for (std::size_t s = 0; s < 3; ++s) {
      f[i].imu[s].gyr_rad_s = amp * w * std::cos(w * t) * Vec3<double>::UnitX() + bias_rad_s;
      f[i].imu[s].q_gs = Quat<double>(Eigen::AngleAxisd(inverse ? -angle : angle, Vec3<double>::UnitX()));
    }
  }
  return f;
}

TEST(OrientationCheck, ASwingWhosePeriodIsTheBlockLengthAgreesWithItsGyro) {
  // Each block starts and ends at the same orientation: its end-to-end turn is only the gyro bias's, and a ratio of
  // that to the bias's own angle once called exact orientations contradicting (about 1, every leg swing near 1 Hz
  // fell back to the orientation-free method).
  const std::vector<KinFrame<double>> good = swinging_at_one_hertz(false);
  const auto g =
      calib::check_orientation_against_gyro<double>(Span<const KinFrame<double>>(good.data(), good.size()), 100.0);
  ASSERT_TRUE(g.checked);
  for (const double m : g.mismatch) {
    EXPECT_LT(m, 0.05);
  }
  // The same motion with the orientations of the other convention is still caught.
  const std::vector<KinFrame<double>> bad = swinging_at_one_hertz(true);
  const auto b =
      calib::check_orientation_against_gyro<double>(Span<const KinFrame<double>>(bad.data(), bad.size()), 100.0);
  for (const double m : b.mismatch) {
    EXPECT_GT(m, 1.0);
  }
}

TEST(OrientationCheck, TenSecondsOfLegSwingWithGoodOrientationsAreSolvedWithThem) {
  // The simulator's 9D orientations integrate the gyros (tilt drift 1 deg/min, a constant heading offset): they must
  // not be refused as contradicting them, which made every method return the same orientation-free answer, tens of
  // centimetres off, on the leg swing's first 10 s (front-back at 0.7-1 Hz, the pelvis nearly still).
  for (const std::uint64_t seed : {22U, 38U}) {  // swings near 1 Hz
    sim::SimConfig c;
    c.motion = sim::Motion::kLegSwing;
    c.seed = seed;
    c.duration_s = 10.0;
    sim::apply_realistic(&c);
    sim::apply_orientation_source(sim::OrientationSource::k9d, c.duration_s, &c.noise);
    const sim::SimOutput out = sim::simulate(c);
    const auto r = host::run_pipeline<double>(out.rec, host::PipelineOptions<double>());
    ASSERT_TRUE(r.has_value()) << r.error();
    EXPECT_NE(r->result.status, calib::CalibStatus::kOrientationContradictsGyro);
    EXPECT_FALSE(r->result.orientation_fallback);
    for (const double m : r->result.orientation_check.mismatch) {
      EXPECT_LT(m, 0.25) << "seed " << seed;
    }
    for (const auto* j : {&r->gate.hip, &r->gate.knee}) {
      EXPECT_NE(j->reason, calib::GateReason::kOrientationGyroMismatch) << "seed " << seed;
    }
    // Against the truth: the swinging knee is determined (perpendicular to its axis), and a hip the gate passes is
    // within its stated accuracy (the pelvis barely turns, so its lever arm mostly is not: the gate must say so).
    const Errors e = errors(r->result, out.truth);
    EXPECT_LT(e.knee_perp_m, 0.02) << "seed " << seed;
    if (r->gate.hip.ok()) {
      EXPECT_LT(e.hip_m, 2.0 * r->gate.hip.accuracy_2sigma_m + 0.005) << "seed " << seed;
    }
  }
}

/// Knee vectors' rms error against the anatomical knee centre (the truth's l_nB, l_nC are those of a knee off its
/// hinge; for a hinge they are the closest point).
double knee_anatomical_error_m(const calib::CalibResult<double>& r, const sim::Truth& t) {
  const Vec3<double> eb = r.lever.l_nb_m - v(t.l_nB_anatomical);
  const Vec3<double> ec = r.lever.l_nc_m - v(t.l_nC_anatomical);
  return std::sqrt(0.5 * (eb.squaredNorm() + ec.squaredNorm()));
}

TEST(KneeAlongAxis, NoCliffAcrossTheOldHingeThreshold) {
  // A fixed hinge-fraction threshold of 0.9 once applied the closest point to a knee 8 % off its axis (its centre
  // moved by the whole closest-point shift, some 6 cm) and solved one 11 % off to a fraction of a millimetre.
  // Weighted by the information, the two get neighbouring answers: no jump of a sizeable part of that shift (a
  // fifth of it: 1 cm). The data's weight grows with the off-axis motion and dominates at 11 %.
  std::array<double, 2> err{};
  std::array<double, 2> weight{};
  std::array<double, 2> shift{};
  const std::array<double, 2> fractions = {0.08, 0.11};
  for (std::size_t i = 0; i < fractions.size(); ++i) {
    sim::SimConfig c;
    c.motion_type = 1;
    c.seed = 1;
    c.duration_s = 20.0;
    c.knee_off_axis_fraction = fractions[i];
    const sim::SimOutput out = sim::simulate(c);
    // The knee model alone: the smoothing window fixed at its default (a window chosen per recording may be longer,
    // which lowers the along-axis information of both fractions alike).
    host::PipelineOptions<double> po;
    po.adapt.choose_window = false;
    const auto r = host::run_pipeline<double>(out.rec, po);
    ASSERT_TRUE(r.has_value()) << r.error();
    err[i] = knee_anatomical_error_m(r->result, out.truth);
    weight[i] = r->result.knee_along_axis_weight;
    shift[i] = std::abs(out.truth.closest_point_shift_m);
  }
  EXPECT_LT(std::abs(err[1] - err[0]), 0.2 * shift[0]) << err[0] << " " << err[1];
  EXPECT_GT(weight[1], weight[0]);
  EXPECT_GT(weight[1], 0.5);
  EXPECT_LT(err[1], 0.5 * shift[1]);  // nearer the anatomical centre than the closest point is
}

}  // namespace
}  // namespace legcal
