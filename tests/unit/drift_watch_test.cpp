// The drift watch (common/drift) on the simulator's realistic walking: a strap slip is reported with the IMU that
// moved, a suit that stays put is not, and the watch does nothing until armed.
#include "legcal/drift/drift_watch.hpp"

#include <gtest/gtest.h>

#include "legcal/sim/presets.hpp"
#include "legcal/sim/simulator.hpp"

namespace {

using legcal::drift::DriftState;
using legcal::drift::DriftWatch;

legcal::sim::SimOutput walk(std::uint64_t seed, double duration_s, int slip_imu, double slip_at_s, double mm) {
  legcal::sim::SimConfig c;
  c.motion = legcal::sim::Motion::kWalk;
  c.seed = seed;
  legcal::sim::apply_realistic(&c);
  c.sampling = legcal::sim::SamplingConfig{};  // the hub samples its wired IMUs at one instant
  c.duration_s = duration_s;
  if (slip_imu >= 0) {
    legcal::sim::StrapSlip s;
    s.imu = slip_imu;
    s.t0_s = slip_at_s;
    s.duration_s = 0.5;
    s.distance_m = 1e-3 * mm;
    s.rotation_deg = 0.0;
    c.artefacts.slips.push_back(s);
  }
  return legcal::sim::simulate(c);
}

template <typename S>
legcal::LeverArms<S> truth_lever(const legcal::sim::Truth& t) {
  legcal::LeverArms<S> l;
  for (int k = 0; k < 3; ++k) {
    const auto u = static_cast<std::size_t>(k);
    l.l_ma_m(k) = static_cast<S>(t.l_mA[u]);
    l.l_mb_m(k) = static_cast<S>(t.l_mB[u]);
    l.l_nb_m(k) = static_cast<S>(t.l_nB[u]);
    l.l_nc_m(k) = static_cast<S>(t.l_nC[u]);
  }
  return l;
}

// Runs the watch over the whole recording; returns the final status.
template <typename S>
legcal::drift::DriftStatus<S> watch(const legcal::sim::SimOutput& out) {
  DriftWatch<S> w;
  w.arm(truth_lever<S>(out.truth), S(0.01));
  for (std::size_t k = 0; k < out.rec.size(); ++k) {
    std::array<legcal::Vec3<S>, 3> acc;
    std::array<legcal::Vec3<S>, 3> gyr;
    for (std::size_t i = 0; i < 3; ++i) {
      const auto& r = out.rec.rows[k][i];
      acc[i] = legcal::Vec3<double>(r.acc_mps2[0], r.acc_mps2[1], r.acc_mps2[2]).cast<S>();
      gyr[i] = legcal::Vec3<double>(r.gyr_rad_s[0], r.gyr_rad_s[1], r.gyr_rad_s[2]).cast<S>();
    }
    if (w.push(acc, gyr).state == DriftState::kSlipped) {
      break;
    }
  }
  return w.status();
}

TEST(DriftWatch, DoesNothingUntilArmed) {
  DriftWatch<double> w;
  std::array<legcal::Vec3<double>, 3> acc;
  acc.fill(legcal::Vec3<double>(0.0, 0.0, 9.81));
  std::array<legcal::Vec3<double>, 3> gyr;
  gyr.fill(legcal::Vec3<double>(0.1, 0.2, 0.3));
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(w.push(acc, gyr).state, DriftState::kOff);
  }
  EXPECT_EQ(w.status().samples, 0U);
}

TEST(DriftWatch, ThighSlipDuringWalkingIsReportedAsTheThigh) {
  const auto out = walk(41, 45.0, 1, 25.0, 20.0);
  const auto st = watch<double>(out);
  ASSERT_EQ(st.state, DriftState::kSlipped);
  EXPECT_EQ(st.moved_imu, 1);
  EXPECT_GT(st.moved_at_s, 25.0);  // never before the slip
  EXPECT_LT(st.moved_at_s, 40.0);
  EXPECT_GT(st.moved_by_m.norm(), 0.010);
}

TEST(DriftWatch, ShankSlipDuringWalkingIsReportedAsTheShank) {
  const auto out = walk(42, 45.0, 2, 25.0, 20.0);
  const auto st = watch<double>(out);
  ASSERT_EQ(st.state, DriftState::kSlipped);
  EXPECT_EQ(st.moved_imu, 2);
  EXPECT_GT(st.moved_at_s, 25.0);
  EXPECT_LT(st.moved_at_s, 40.0);
}

TEST(DriftWatch, WalkingWithoutASlipIsNotReported) {
  const auto out = walk(43, 90.0, -1, 0.0, 0.0);
  const auto st = watch<double>(out);
  EXPECT_EQ(st.state, DriftState::kWatching);
  EXPECT_EQ(st.moved_imu, -1);
  EXPECT_NEAR(st.watched_s, 90.0, 0.5);  // all of it watched (the smoothing filter's delay aside)
}

TEST(DriftWatch, FloatGivesTheSameVerdict) {
  const auto out = walk(41, 45.0, 1, 25.0, 20.0);
  const auto d = watch<double>(out);
  const auto f = watch<float>(out);
  ASSERT_EQ(f.state, DriftState::kSlipped);
  EXPECT_EQ(f.moved_imu, d.moved_imu);
  EXPECT_NEAR(static_cast<double>(f.moved_at_s), d.moved_at_s, 1.0);
}

}  // namespace
