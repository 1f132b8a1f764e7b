// The block-score sandwich covariance (calib/uncertainty.hpp) and the gate (calib/gate.hpp).
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/calib/gate.hpp"
#include "legcal/calib/uncertainty.hpp"

namespace legcal {
namespace {

// y_t = a_t . x + e_t with smooth regressors and AR(1) noise (correlation time ~ 1 / (1 - phi) samples): the
// white-noise Fisher covariance is too small by about (1 + phi) / (1 - phi) on such data.
struct LinearProblem {
  std::vector<Vec3<double>> a;
  std::vector<double> y;
  template <class Sink>
  void evaluate(const Vec3<double>& x, Sink& sink) const {
    for (std::size_t t = 0; t < y.size(); ++t) {
      const double r = a[t].dot(x) - y[t];
      sink.add_scalar(r, a[t].transpose());
    }
  }
};

LinearProblem correlated_problem(std::mt19937_64& rng, const Vec3<double>& x_true, double phi, std::size_t n,
                                 double step_at_half = 0.0) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 6.283);
  LinearProblem p;
  const double f1 = 0.05 + 0.02 * g(rng) * 0.1;
  const double ph[3] = {u(rng), u(rng), u(rng)};
  double e = 0.0;
  for (std::size_t t = 0; t < n; ++t) {
    const double tt = static_cast<double>(t);
    const Vec3<double> a(std::sin(f1 * tt + ph[0]), std::cos(0.7 * f1 * tt + ph[1]),
                         0.5 + std::sin(1.3 * f1 * tt + ph[2]));
    e = phi * e + std::sqrt(1.0 - phi * phi) * 0.1 * g(rng);
    Vec3<double> x = x_true;
    if (t >= n / 2) {
      x(0) += step_at_half;  // a strap that slipped: the parameter changes mid-window
    }
    p.a.push_back(a);
    p.y.push_back(a.dot(x) + e);
  }
  return p;
}

struct Fit {
  Vec3<double> x;
  Mat3<double> h;
  double sigma2;
};

Fit fit(const LinearProblem& p) {
  Fit f;
  f.h.setZero();
  Vec3<double> b = Vec3<double>::Zero();
  for (std::size_t t = 0; t < p.y.size(); ++t) {
    f.h += p.a[t] * p.a[t].transpose();
    b += p.a[t] * p.y[t];
  }
  f.x = f.h.ldlt().solve(b);
  double ss = 0.0;
  for (std::size_t t = 0; t < p.y.size(); ++t) {
    ss += std::pow(p.a[t].dot(f.x) - p.y[t], 2);
  }
  f.sigma2 = ss / static_cast<double>(p.y.size() - 3);
  return f;
}

TEST(SandwichCovariance, CoversTheErrorOfCorrelatedNoiseWhereTheFisherSigmaDoesNot) {
  const Vec3<double> x_true(0.1, -0.2, 0.3);
  std::mt19937_64 rng(17);
  int within_sandwich = 0;
  int within_fisher = 0;
  int total = 0;
  std::vector<double> ratio;
  for (int seed = 0; seed < 150; ++seed) {
    const LinearProblem p = correlated_problem(rng, x_true, 0.9, 2000);
    const Fit f = fit(p);
    const auto sw = calib::sandwich_covariance<double, 3, 3>(p, f.x, f.h, 100, 1, solver::Loss::kTrivial, 1.0, 4,
                                                             static_cast<std::uint32_t>(p.y.size() / 2));
    ASSERT_TRUE(sw.ok);
    ASSERT_EQ(sw.blocks, 20);
    const Mat3<double> fisher = f.sigma2 * f.h.inverse();
    const double scale = calib::sandwich_scale<double>(sw.blocks, calib::UncertaintyOptions<double>());
    for (int i = 0; i < 3; ++i) {
      const double e = std::fabs(f.x(i) - x_true(i));
      within_sandwich += e <= 2.0 * std::sqrt(scale * sw.covariance(i, i)) ? 1 : 0;
      within_fisher += e <= 2.0 * std::sqrt(fisher(i, i)) ? 1 : 0;
      ratio.push_back(sw.covariance(i, i) / fisher(i, i));
      ++total;
    }
  }
  const double cov_sw = static_cast<double>(within_sandwich) / total;
  const double cov_fisher = static_cast<double>(within_fisher) / total;
  EXPECT_GT(cov_sw, 0.88) << "sandwich coverage";
  EXPECT_LT(cov_sw, 0.995);
  EXPECT_LT(cov_fisher, 0.75) << "the white-noise sigma should under-cover on AR(1) noise";
  std::sort(ratio.begin(), ratio.end());
  EXPECT_GT(ratio[ratio.size() / 2], 5.0) << "median variance ratio sandwich / Fisher ((1+phi)/(1-phi) = 19)";
}

TEST(SandwichCovariance, WhiteNoiseGivesTheFisherCovariance) {
  std::mt19937_64 rng(3);
  const LinearProblem p = correlated_problem(rng, Vec3<double>(1, 2, 3), 0.0, 4000);
  const Fit f = fit(p);
  const auto sw = calib::sandwich_covariance<double, 3, 3>(p, f.x, f.h, 50, 1, solver::Loss::kTrivial, 1.0, 4, 2000);
  ASSERT_TRUE(sw.ok);
  const Mat3<double> fisher = f.sigma2 * f.h.inverse();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(sw.covariance(i, i) / fisher(i, i), 1.0, 0.45) << i;
  }
}

TEST(SandwichCovariance, TooFewBlocksIsNotAnEstimate) {
  std::mt19937_64 rng(5);
  const LinearProblem p = correlated_problem(rng, Vec3<double>(1, 2, 3), 0.5, 300);
  const Fit f = fit(p);
  const auto sw = calib::sandwich_covariance<double, 3, 3>(p, f.x, f.h, 100, 1, solver::Loss::kTrivial, 1.0, 4, 150);
  EXPECT_EQ(sw.blocks, 3);
  EXPECT_FALSE(sw.ok);
}

TEST(SandwichCovariance, HalvesDifferenceFindsAParameterThatChangedMidWindow) {
  std::mt19937_64 rng(9);
  int steady_alarms = 0;
  int step_found = 0;
  for (int k = 0; k < 20; ++k) {
    for (const double step : {0.0, 0.3}) {
      const LinearProblem p = correlated_problem(rng, Vec3<double>(0.1, -0.2, 0.3), 0.9, 3000, step);
      const Fit f = fit(p);
      const auto sw =
          calib::sandwich_covariance<double, 3, 3>(p, f.x, f.h, 100, 1, solver::Loss::kTrivial, 1.0, 4, 1500);
      ASSERT_TRUE(sw.ok);
      const double z = std::fabs(sw.halves_difference(0)) / std::sqrt(sw.halves_variance_factor * sw.covariance(0, 0));
      if (step == 0.0) {
        steady_alarms += z > 4.0 ? 1 : 0;
      } else {
        step_found += z > 4.0 ? 1 : 0;
        // The one-step estimate of the difference is close to the true change (x_1 - x_2 = -step).
        EXPECT_NEAR(sw.halves_difference(0), -step, 0.1);
      }
    }
  }
  EXPECT_LE(steady_alarms, 1);
  EXPECT_GE(step_found, 18);
}

TEST(StudentT, QuantilesMatchTables) {
  EXPECT_NEAR(calib::student_t975(4.0), 2.776, 0.01);
  EXPECT_NEAR(calib::student_t975(9.0), 2.262, 0.005);
  EXPECT_NEAR(calib::student_t975(29.0), 2.045, 0.002);
}

// --- the gate -----------------------------------------------------------------------------------------------

calib::CalibResult<double> good_result() {
  calib::CalibResult<double> r;
  r.status = calib::CalibStatus::kOk;
  r.lever.l_ma_m = Vec3<double>(0.10, -0.02, 0.05);
  r.lever.l_mb_m = Vec3<double>(-0.20, 0.01, 0.06);
  r.lever.l_nb_m = Vec3<double>(0.21, 0.00, 0.05);  // thigh 0.41 m
  r.lever.l_nc_m = Vec3<double>(-0.15, 0.02, 0.04);
  r.uncertainty_ok = true;
  r.uncertainty_blocks = 30;
  r.covariance_m2 = MatN<double, 12>::Identity() * 0.002 * 0.002;  // 2 sigma = 4 mm
  r.std_m = LeverArms<double>::from_stacked(VecN<double, 12>::Constant(0.002));
  r.halves_covariance_m2 = MatN<double, 12>::Identity() * 0.003 * 0.003;
  return r;
}

calib::GateResult<double> gate(const calib::CalibResult<double>& r) {
  return calib::evaluate_gate<double>(FrameView<double>(), 100.0, false, r, calib::GateOptions<double>());
}

// Frames whose IMUs turn at rate w about x (each with its own offset), with orientations that either follow the
// gyro or stand still.
std::vector<KinFrame<double>> turning_frames(bool orientation_follows_gyro) {
  std::vector<KinFrame<double>> f(500);
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double t = static_cast<double>(i) / 100.0;
    for (std::size_t s = 0; s < 3; ++s) {
      const Vec3<double> axis = s == 1 ? Vec3<double>::UnitY() : Vec3<double>::UnitX();
      const double rate = 1.0 + 0.5 * static_cast<double>(s);
      f[i].imu[s].gyr_rad_s = rate * axis;
      const double angle = orientation_follows_gyro ? rate * t : 0.0;
      f[i].imu[s].q_gs = Quat<double>(Eigen::AngleAxisd(angle, axis));
    }
  }
  return f;
}

TEST(Gate, AnAccurateConsistentPlausibleResultIsOk) {
  const auto g = gate(good_result());
  EXPECT_TRUE(g.ok());
  EXPECT_EQ(g.hip.verdict, calib::Verdict::kOk);
  EXPECT_EQ(g.knee.reason, calib::GateReason::kNone);
  EXPECT_NEAR(g.hip.accuracy_2sigma_m, 0.004, 1e-9);
  EXPECT_NEAR(g.thigh_length_m, (Vec3<double>(-0.20, 0.01, 0.06) - Vec3<double>(0.21, 0.0, 0.05)).norm(), 1e-12);
}

TEST(Gate, AWideSigmaNeedsMoreMotionAndSaysWhich) {
  auto r = good_result();
  // The hip's weakest direction lies in l_mA: the pelvis barely moved.
  r.covariance_m2(0, 0) = 0.02 * 0.02;
  auto g = gate(r);
  EXPECT_EQ(g.hip.verdict, calib::Verdict::kNeedsMoreMotion);
  EXPECT_EQ(g.hip.reason, calib::GateReason::kSigmaAboveTarget);
  EXPECT_EQ(g.hip.hint, calib::MotionHint::kPelvis);
  EXPECT_TRUE(g.knee.ok());
  EXPECT_FALSE(g.ok());
  // A knee that moved about one axis only.
  r = good_result();
  r.covariance_m2(7, 7) = 0.02 * 0.02;
  std::vector<KinFrame<double>> f = turning_frames(true);
  for (auto& k : f) {
    k.imu[1].gyr_rad_s = Vec3<double>(0, 0, 0);  // B stands still: the knee turns about C's x only
    k.imu[1].q_gs = Quat<double>::Identity();
  }
  g = calib::evaluate_gate<double>(Span<const KinFrame<double>>(f.data(), f.size()), 100.0, true, r,
                                   calib::GateOptions<double>());
  EXPECT_EQ(g.knee.verdict, calib::Verdict::kNeedsMoreMotion);
  EXPECT_EQ(g.knee.hint, calib::MotionHint::kSecondAxis);
  EXPECT_LT(g.knee.axis_spread, 0.05);
}

TEST(Gate, AWindowTooShortForTheScatterNeedsMoreMotion) {
  auto r = good_result();
  r.uncertainty_ok = false;
  r.std_m = LeverArms<double>::from_stacked(VecN<double, 12>::Constant(std::numeric_limits<double>::infinity()));
  const auto g = gate(r);
  EXPECT_EQ(g.hip.verdict, calib::Verdict::kNeedsMoreMotion);
  EXPECT_EQ(g.hip.reason, calib::GateReason::kNoUncertainty);
  EXPECT_EQ(g.knee.reason, calib::GateReason::kNoUncertainty);
}

TEST(Gate, HalvesThatDisagreeAreInconsistent) {
  auto r = good_result();
  r.halves_difference_m(9) = 0.03;  // l_nC.x: 30 mm between the halves against a 3.6 mm sigma
  const auto g = gate(r);
  EXPECT_TRUE(g.hip.ok());
  EXPECT_EQ(g.knee.verdict, calib::Verdict::kInconsistent);
  EXPECT_EQ(g.knee.reason, calib::GateReason::kHalvesDisagree);
  EXPECT_GT(g.knee.halves_z, 8.0);
}

TEST(Gate, OrientationsThatDoNotTurnWithTheGyroAreInconsistent) {
  const auto r = good_result();
  const std::vector<KinFrame<double>> good = turning_frames(true);
  auto g = calib::evaluate_gate<double>(Span<const KinFrame<double>>(good.data(), good.size()), 100.0, true, r,
                                        calib::GateOptions<double>());
  EXPECT_LT(g.hip.orientation_gyro_mismatch, 0.01);
  EXPECT_TRUE(g.ok());
  const std::vector<KinFrame<double>> frozen = turning_frames(false);
  g = calib::evaluate_gate<double>(Span<const KinFrame<double>>(frozen.data(), frozen.size()), 100.0, true, r,
                                   calib::GateOptions<double>());
  EXPECT_EQ(g.hip.verdict, calib::Verdict::kInconsistent);
  EXPECT_EQ(g.hip.reason, calib::GateReason::kOrientationGyroMismatch);
  EXPECT_EQ(g.knee.reason, calib::GateReason::kOrientationGyroMismatch);
  EXPECT_NEAR(g.hip.orientation_gyro_mismatch, 1.0, 1e-6);
}

// A hinge knee's along-axis shift (both knee lever arms along the axis) is unobservable: a wide sigma there alone
// does not keep the knee from ok, the same sigma across the axis does, and a knee that is not a hinge is judged in
// every direction.
TEST(Gate, AHingeKneeIsJudgedAcrossItsAxis) {
  auto r = good_result();
  r.knee_axis_b = Vec3<double>(0.0, 0.0, 1.0);
  r.knee_axis_c = Vec3<double>(0.0, 0.6, 0.8);
  r.knee_is_hinge = true;
  VecN<double, 6> along;
  along << r.knee_axis_b, r.knee_axis_c;
  along.normalize();
  r.covariance_m2.block<6, 6>(6, 6) += 0.05 * 0.05 * along * along.transpose();  // 2 sigma 10 cm along the axis
  auto g = gate(r);
  EXPECT_TRUE(g.knee.ok()) << g.knee.accuracy_2sigma_m;
  EXPECT_NEAR(g.knee.accuracy_2sigma_m, 0.004, 1e-6);
  r.knee_is_hinge = false;
  g = gate(r);
  EXPECT_EQ(g.knee.verdict, calib::Verdict::kNeedsMoreMotion);
  EXPECT_NEAR(g.knee.accuracy_2sigma_m, 2.0 * std::sqrt(0.002 * 0.002 + 0.05 * 0.05), 1e-6);
  r = good_result();
  r.knee_axis_b = Vec3<double>(0.0, 0.0, 1.0);
  r.knee_axis_c = Vec3<double>(0.0, 0.6, 0.8);
  r.knee_is_hinge = true;
  r.covariance_m2(6, 6) += 0.05 * 0.05;  // l_nB.x, across the axis
  g = gate(r);
  EXPECT_EQ(g.knee.verdict, calib::Verdict::kNeedsMoreMotion);
  EXPECT_TRUE(g.hip.ok());
}

TEST(Gate, AnImpossibleThighOrLeverArmIsImplausible) {
  auto r = good_result();
  r.lever.l_nb_m = Vec3<double>(-0.10, 0.01, 0.06);  // thigh 0.10 m
  auto g = gate(r);
  EXPECT_EQ(g.hip.verdict, calib::Verdict::kImplausible);
  EXPECT_EQ(g.knee.verdict, calib::Verdict::kImplausible);
  EXPECT_EQ(g.hip.reason, calib::GateReason::kThighLength);
  r = good_result();
  r.lever.l_nb_m = Vec3<double>(0.45, 0.00, 0.05);  // thigh 0.65 m and l_nB over 0.40 m
  g = gate(r);
  EXPECT_EQ(g.hip.reason, calib::GateReason::kThighLength);
  EXPECT_EQ(g.knee.reason, calib::GateReason::kLeverArmTooLong);
  r = good_result();
  r.lever.l_ma_m = Vec3<double>(0.42, 0.0, 0.05);
  g = gate(r);
  EXPECT_EQ(g.hip.verdict, calib::Verdict::kImplausible);
  EXPECT_EQ(g.hip.reason, calib::GateReason::kLeverArmTooLong);
  EXPECT_TRUE(g.knee.ok());
}

TEST(Gate, AnUnsolvedCalibrationIsNeverOk) {
  auto r = good_result();
  r.status = calib::CalibStatus::kNoConvergence;
  auto g = gate(r);
  EXPECT_EQ(g.hip.verdict, calib::Verdict::kInconsistent);
  EXPECT_EQ(g.hip.reason, calib::GateReason::kNotSolved);
  r.status = calib::CalibStatus::kAxisEstimationFailed;
  g = gate(r);
  EXPECT_EQ(g.knee.verdict, calib::Verdict::kNeedsMoreMotion);
  EXPECT_FALSE(g.ok());
}

}  // namespace
}  // namespace legcal
