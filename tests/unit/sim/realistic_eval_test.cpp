// `legcal-lab eval`'s realistic condition: disjoint seed sets, the window configuration, and a tiny run whose results
// carry per window and estimator what coverage and gate tables need (estimates, truth, 1-sigma, status, excitation).
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "legcal/eval/realistic.hpp"
#include "legcal/eval/report.hpp"

namespace legcal::eval {
namespace {

TEST(EvalRealistic, TuneAndReportSeedsAreDisjointAndShared) {
  std::set<std::uint64_t> tune;
  std::set<std::uint64_t> report;
  const std::size_t motions = realistic_motions().size();
  for (std::size_t m = 0; m < motions; ++m) {
    for (std::size_t k = 0; k < 200; ++k) {
      tune.insert(realistic_seed(Split::kTune, 1, m, k));
      report.insert(realistic_seed(Split::kReport, 1, m, k));
    }
  }
  EXPECT_EQ(tune.size(), motions * 200);  // no seed repeats within a set either
  EXPECT_EQ(report.size(), motions * 200);
  for (const std::uint64_t s : tune) {
    EXPECT_EQ(report.count(s), 0U);
  }
  EXPECT_NE(realistic_seed(Split::kReport, 1, 0, 0), realistic_seed(Split::kReport, 2, 0, 0));
}

TEST(EvalRealistic, WindowConfigurationIsThePresetWithTheSource) {
  const RealisticMotion walk{"walk-1.6", sim::Motion::kWalk, 1.6};
  const sim::SimConfig c = realistic_window_config(walk, 20.0, sim::OrientationSource::k6d, 77, 100.0);
  EXPECT_EQ(c.resolved_motion(), sim::Motion::kWalk);
  EXPECT_DOUBLE_EQ(*c.speed_mps, 1.6);
  EXPECT_DOUBLE_EQ(c.duration_s, 20.0);
  EXPECT_EQ(c.artefacts.soft_tissue, 1.0);
  EXPECT_EQ(c.artefacts.wobble, 1.0);
  EXPECT_EQ(c.artefacts.impact, 1.0);
  EXPECT_GT(c.knee_off_axis_fraction, 0.0);
  EXPECT_GT(c.noise.gyr_noise_rad_s, 0.0);
  EXPECT_EQ(c.noise.ori_heading_uniform_deg, 180.0);
  EXPECT_FALSE(c.with_mag);
  EXPECT_GT(c.sampling.offset_max_s, 0.0);
  const RealisticMotion t1{"type1", sim::Motion::kType1, 0.0};
  const sim::SimConfig p = realistic_window_config(t1, 10.0, sim::OrientationSource::k9d, 77, 100.0);
  ASSERT_TRUE(p.axis_isolation.has_value());
  EXPECT_FALSE(*p.axis_isolation);
  EXPECT_TRUE(p.with_mag);
}

TEST(EvalRealistic, TinyRunKeepsEverythingPerWindowAndIsIndependentOfThreads) {
  RealisticOptions o = quick_realistic(RealisticOptions{});
  o.motions.resize(1);  // walking
  o.sources = {sim::OrientationSource::k9d};
  o.threads = 2;
  std::vector<RealisticEstimator> est = {pipeline_estimator("relative"), pipeline_estimator("auto")};
  const nlohmann::ordered_json r = run_realistic(o, est);
  o.threads = 1;
  const nlohmann::ordered_json r1 = run_realistic(o, est);
  EXPECT_EQ(r["windows"], r1["windows"]);
  ASSERT_EQ(r["windows"].size(), 1U);
  const auto& w = r["windows"][0];
  EXPECT_EQ(w["motion"], "walk-1.2");
  EXPECT_EQ(w["truth"]["lever_m"].size(), 12U);
  EXPECT_GT(w["imu_motion_on_segment"]["B"]["max_m"].get<double>(), 0.0);
  for (const char* name : {"relative", "auto"}) {
    const auto& e = w["estimates"][name];
    EXPECT_EQ(e["lever_m"].size(), 12U) << name;
    EXPECT_EQ(e["sigma_m"].size(), 12U) << name;
    EXPECT_TRUE(e["status"].is_string()) << name;
    EXPECT_TRUE(e["excitation"]["hip"].is_number()) << name;
    // The recorded RMSE is the one of the recorded estimate against the recorded truth (the metric by hand).
    double sum = 0.0;
    for (std::size_t k = 0; k < 6; ++k) {
      const double d = e["lever_m"][k].get<double>() - w["truth"]["lever_m"][k].get<double>();
      sum += d * d;
    }
    EXPECT_NEAR(std::sqrt(sum / 2.0), e["hip_rmse_m"].get<double>(), 1e-12) << name;
  }
  // The report renders from the JSON alone.
  const std::string md = realistic_report_md(r);
  EXPECT_NE(md.find("walk-1.2"), std::string::npos);
  EXPECT_NE(md.find("relative"), std::string::npos);
}

}  // namespace
}  // namespace legcal::eval
