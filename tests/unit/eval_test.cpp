// `legcal-lab eval`: the error metric by hand, percentiles, and a tiny run whose results must show the paper's
// qualitative findings (Seel worse on type 1, the coupled method independent of its start).
#include "legcal/eval/eval.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "legcal/eval/report.hpp"

namespace legcal {
namespace {

TEST(EvalMetric, HipIn3DKneePerpendicularToItsAxis) {
  sim::Truth t;
  t.l_mA = {0.1, 0.0, 0.0};
  t.l_mB = {0.0, 0.1, 0.0};
  t.l_nB = {0.2, 0.0, 0.0};
  t.l_nC = {0.0, 0.0, 0.2};
  t.knee_axis_B = {0.0, 1.0, 0.0};
  t.knee_axis_C = {0.0, 0.0, 1.0};
  // Hip: 3 mm and 4 mm off in 3-D. Knee: 5 mm along each axis (invisible to the main metric) plus 2 mm across.
  const std::array<std::array<double, 3>, 4> est = {
      {{0.103, 0.0, 0.0}, {0.0, 0.1, 0.004}, {0.202, 0.005, 0.0}, {0.0, 0.002, 0.205}}};
  const eval::Errors e = eval::errors_against_truth(est, t);
  EXPECT_NEAR(e.hip_rmse_m, std::sqrt((9e-6 + 16e-6) / 2.0), 1e-12);
  EXPECT_NEAR(e.knee_perp_rmse_m, 0.002, 1e-12);
  EXPECT_NEAR(e.rmse_m, std::sqrt((9e-6 + 16e-6 + 4e-6 + 4e-6) / 4.0), 1e-12);
  EXPECT_NEAR(e.rmse_3d_m, std::sqrt((9e-6 + 16e-6 + 29e-6 + 29e-6) / 4.0), 1e-12);
}

TEST(EvalMetric, PercentileInterpolatesBetweenRanks) {
  EXPECT_DOUBLE_EQ(eval::percentile({3.0, 1.0, 2.0}, 50.0), 2.0);
  EXPECT_DOUBLE_EQ(eval::percentile({1.0, 2.0, 3.0, 4.0}, 50.0), 2.5);
  EXPECT_DOUBLE_EQ(eval::percentile({1.0, 2.0, 3.0, 4.0, 5.0}, 90.0), 4.6);
  EXPECT_TRUE(std::isnan(eval::percentile({}, 50.0)));
}

TEST(Eval, TinyRunShowsThePapersFindingsAndIsIndependentOfThreads) {
  eval::Options o = eval::quick_options(eval::Options());
  o.configurations = 1;
  o.fig4_mountings = 1;
  o.fig6_initials = 3;
  o.duration_s = 25.0;
  o.threads = 2;
  const nlohmann::ordered_json r = eval::run_all(o);
  o.threads = 1;
  const nlohmann::ordered_json r1 = eval::run_all(o);
  EXPECT_EQ(r["fig5"], r1["fig5"]);  // every job owns its seed and its slot
  EXPECT_EQ(r["fig6"], r1["fig6"]);

  const auto median = [&](const char* cond, const char* type, const char* est) {
    std::vector<double> v;
    for (const auto& run : r["fig5"][cond][type][est]) {
      v.push_back(run["rmse_m"].get<double>());
    }
    return eval::percentile(v, 50.0);
  };
  // Type 1 (little variation, pelvis in phase with the swing) is where Seel's norm model fails.
  EXPECT_GT(median("paper", "type1", "seel (paper)"), 2.0 * median("paper", "type1", "relative (paper)"));
  // legcal's default under MEMS errors and orientation drift stays in the millimetres.
  EXPECT_LT(median("mems_drift", "type1", "legcal best"), 0.005);
  EXPECT_LT(median("mems_drift", "type2", "legcal best"), 0.005);
  // The coupled method lands on one solution whatever its start.
  for (const char* type : {"type1", "type2"}) {
    for (const auto& run : r["fig6"][type]["coupled (legcal)"]) {
      // Solved from every start; with the honest sigma a poorly excited joint may read insufficient_excitation,
      // which says how well the window determines it, not where the solver went.
      EXPECT_TRUE(run["status"] == "ok" || run["status"] == "insufficient_excitation") << run["status"];
      EXPECT_LT(run["deviation_from_median_m"].get<double>(), 1e-3);
    }
  }
}

}  // namespace
}  // namespace legcal
