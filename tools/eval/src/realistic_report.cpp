// report.md's section on the realistic condition and its targets, computed from run_realistic's JSON.
#include "realistic_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "legcal/eval/realistic.hpp"
#include "legcal/eval/report.hpp"

namespace legcal::eval {
namespace {

using Json = nlohmann::ordered_json;
constexpr double kMm = 1e3;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

struct Filter {
  std::string motion;       ///< empty: any; "walk": any walk-*
  std::string orientation;  ///< empty: any
  double window_s = 0.0;    ///< 0: any
};

bool matches(const Json& w, const Filter& f) {
  const std::string m = w["motion"].get<std::string>();
  if (!f.motion.empty()) {
    if (f.motion == "walk" ? m.rfind("walk", 0) != 0 : m != f.motion) {
      return false;
    }
  }
  if (!f.orientation.empty() && w["orientation"].get<std::string>() != f.orientation) {
    return false;
  }
  return f.window_s <= 0.0 || w["window_s"].get<double>() == f.window_s;
}

// RMSE of an estimator over the matching windows; a window whose input was refused counts as infinitely wrong.
std::vector<double> rmse(const Json& r, const std::string& est, const Filter& f) {
  std::vector<double> v;
  for (const Json& w : r["windows"]) {
    if (!matches(w, f)) {
      continue;
    }
    const Json& e = w["estimates"][est];
    v.push_back(e["rmse_m"].is_number() ? e["rmse_m"].get<double>() : INFINITY);
  }
  return v;
}

std::vector<double> floor_rmse(const Json& r, const Filter& f) {
  std::vector<double> v;
  for (const Json& w : r["windows"]) {
    if (matches(w, f)) {
      v.push_back(w["displacement_floor"]["rmse_m"].get<double>());
    }
  }
  return v;
}

std::string cell(const std::vector<double>& v) {
  if (v.empty()) {
    return "-";
  }
  return fmt("%.1f", percentile(v, 50) * kMm) + " / " + fmt("%.1f", percentile(v, 90) * kMm);
}

std::vector<std::string> strings(const Json& a) {
  std::vector<std::string> out;
  for (const Json& x : a) {
    out.push_back(x.get<std::string>());
  }
  return out;
}

std::string window_name(double w) {
  return fmt("%.0f", w) + " s";
}

}  // namespace

std::vector<TargetCheck> realistic_targets(const nlohmann::ordered_json& r) {
  std::vector<TargetCheck> t;
  const std::string est = r["meta"]["default_estimator"].get<std::string>();
  auto med = [&](const Filter& f) { return percentile(rmse(r, est, f), 50); };
  auto p90 = [&](const Filter& f) { return percentile(rmse(r, est, f), 90); };
  auto have = [&](const Filter& f) { return !rmse(r, est, f).empty(); };
  const std::string who = "default (" + est + "), ";
  struct Group {
    std::string motion;
    std::string label;
    double median_mm;
    double p90_mm;  ///< 0: no p90 target
  };
  for (const Group& g : {Group{"walk", "walking", 5.0, 10.0}, Group{"type1", "type 1", 5.0, 10.0},
                         Group{"type2", "type 2", 3.0, 0.0}, Group{"mixed", "mixed (rich) motion", 3.0, 0.0}}) {
    const Filter f30{g.motion, "9d", 30.0};
    if (!have(f30)) {
      continue;
    }
    const double m30 = med(f30);
    t.push_back({who + g.label + ", 30 s, 9D: median RMSE", fmt("%.2f", m30 * kMm) + " mm",
                 "<= " + fmt("%.0f", g.median_mm) + " mm", m30 * kMm <= g.median_mm});
    if (g.p90_mm > 0.0) {
      const double q = p90(f30);
      t.push_back({who + g.label + ", 30 s, 9D: p90 RMSE", fmt("%.2f", q * kMm) + " mm",
                   "<= " + fmt("%.0f", g.p90_mm) + " mm", q * kMm <= g.p90_mm});
    }
    const Filter f10{g.motion, "9d", 10.0};
    if (have(f10)) {
      const double m10 = med(f10);
      t.push_back({who + g.label + ", 10 s against 30 s, 9D: median ratio",
                   fmt("%.2f", m10 / m30) + "x (" + fmt("%.2f", m10 * kMm) + " mm)", "<= 1.5x", m10 <= 1.5 * m30});
    }
    const Filter f6{g.motion, "6d", 30.0};
    if (have(f6)) {
      const double m6 = med(f6);
      t.push_back({who + g.label + ", 6D against 9D, 30 s: median ratio",
                   fmt("%.2f", m6 / m30) + "x (" + fmt("%.2f", m6 * kMm) + " mm)", "<= 1.5x", m6 <= 1.5 * m30});
    }
  }
  return t;
}

std::string realistic_report_md(const nlohmann::ordered_json& r) {
  const Json& m = r["meta"];
  const std::vector<std::string> est = strings(m["estimators"]);
  const std::vector<std::string> motions = strings(m["motions"]);
  const std::vector<std::string> sources = strings(m["orientation_sources"]);
  std::vector<double> windows;
  for (const Json& w : m["windows_s"]) {
    windows.push_back(w.get<double>());
  }
  std::ostringstream o;
  o << "## Realistic condition (main)\n\n";
  o << m["window_count"].get<std::size_t>() << " windows: " << motions.size() << " motions x " << windows.size()
    << " window lengths x " << sources.size() << " orientation sources x " << m["bodies"].get<int>()
    << " bodies (seeds), split `" << m["split"].get<std::string>() << "` (base seed " << m["seed"].get<std::uint64_t>()
    << "), " << fmt("%.0f", m["rate_hz"].get<double>()) << " Hz, " << fmt("%.1f", m["elapsed_s"].get<double>())
    << " s on " << m["threads"].get<unsigned>() << " threads.\n\n";
  o << "Every window: `legcal-lab simulate --preset realistic` (soft-tissue motion of the IMUs with the joint angles, "
       "heel-strike wobble and impacts, a knee 3-25 % off its hinge (drawn per body), consumer-MEMS errors, "
       "sample-time offsets up to "
       "+-5 ms and clock drift up to +-50 ppm), no axis-isolation phase, axes estimated. Orientation sources: *9d* "
       "= a common heading (1 deg/min tilt drift, N(0, 2 deg) heading offset per IMU); *6d* = each IMU's own "
       "heading (offsets uniform over +-180 deg, drift 0.1 deg/s 1-sigma), no magnetometer; *mag-disturbed* = 9d "
       "with 5 s episodes pulling each IMU's heading by up to 15 deg. The truth is the nominal mounting in the "
       "neutral pose (docs/simulator.md); *floor* is the RMSE a calibration that found each IMU's mean position and "
       "orientation on its segment over the window exactly would still have. Estimators: `legcal calibrate --input` "
       "with the method forced (its "
       "default preprocessing). RMSE as in the paper experiments below (hip vectors 3-D, knee vectors perpendicular "
       "to the knee axis), median / p90 in mm.\n\n";

  o << "### All motions: median / p90 RMSE [mm]\n\n| estimator |";
  for (const std::string& s : sources) {
    for (const double w : windows) {
      o << " " << s << " " << window_name(w) << " |";
    }
  }
  o << " not ok |\n|---|";
  for (std::size_t k = 0; k < sources.size() * windows.size() + 1; ++k) {
    o << "---|";
  }
  o << "\n";
  for (const std::string& e : est) {
    o << "| " << e << " |";
    for (const std::string& s : sources) {
      for (const double w : windows) {
        o << " " << cell(rmse(r, e, {"", s, w})) << " |";
      }
    }
    std::size_t bad = 0;
    std::size_t all = 0;
    for (const Json& w : r["windows"]) {
      bad += w["estimates"][e]["status"] != "ok" ? 1U : 0U;
      ++all;
    }
    o << " " << bad << " of " << all << " |\n";
  }
  o << "| floor |";
  for (const std::string& s : sources) {
    for (const double w : windows) {
      o << " " << cell(floor_rmse(r, {"", s, w})) << " |";
    }
  }
  o << " |\n";

  const double w_long = *std::max_element(windows.begin(), windows.end());
  const double w_short = *std::min_element(windows.begin(), windows.end());
  for (const std::string& s : sources) {
    o << "\n### Per motion, " << s << ": median / p90 RMSE [mm], " << window_name(w_long);
    if (w_short != w_long) {
      o << " and " << window_name(w_short);
    }
    o << "\n\n| motion |";
    for (const std::string& e : est) {
      o << " " << e << " " << window_name(w_long) << " |";
      if (w_short != w_long) {
        o << " " << e << " " << window_name(w_short) << " |";
      }
    }
    o << " floor " << window_name(w_long) << " |\n|---|";
    for (std::size_t k = 0; k < est.size() * (w_short != w_long ? 2 : 1) + 1; ++k) {
      o << "---|";
    }
    o << "\n";
    for (const std::string& mo : motions) {
      o << "| " << mo << " |";
      for (const std::string& e : est) {
        o << " " << cell(rmse(r, e, {mo, s, w_long})) << " |";
        if (w_short != w_long) {
          o << " " << cell(rmse(r, e, {mo, s, w_short})) << " |";
        }
      }
      o << " " << cell(floor_rmse(r, {mo, s, w_long})) << " |\n";
    }
  }

  o << "\n### Status counts (all windows)\n\n| estimator | statuses |\n|---|---|\n";
  for (const std::string& e : est) {
    std::map<std::string, std::size_t> counts;
    for (const Json& w : r["windows"]) {
      ++counts[w["estimates"][e]["status"].get<std::string>()];
    }
    o << "| " << e << " |";
    bool first = true;
    for (const auto& [status, n] : counts) {
      o << (first ? " " : ", ") << status << " " << n;
      first = false;
    }
    o << " |\n";
  }

  o << "\n### IMU motion on its segment: median over windows of the per-window max / RMS [mm, deg]\n\n"
       "| motion | A | B | C |\n|---|---|---|---|\n";
  for (const std::string& mo : motions) {
    o << "| " << mo << " |";
    for (const char* imu : {"A", "B", "C"}) {
      std::vector<double> mx, rms, mxd, rmsd;
      for (const Json& w : r["windows"]) {
        if (w["motion"] == mo) {
          const Json& x = w["imu_motion_on_segment"][imu];
          mx.push_back(x["max_m"].get<double>());
          rms.push_back(x["rms_m"].get<double>());
          mxd.push_back(x["max_deg"].get<double>());
          rmsd.push_back(x["rms_deg"].get<double>());
        }
      }
      o << " " << fmt("%.1f", percentile(mx, 50) * kMm) << " / " << fmt("%.1f", percentile(rms, 50) * kMm) << " mm, "
        << fmt("%.1f", percentile(mxd, 50)) << " / " << fmt("%.1f", percentile(rmsd, 50)) << " deg |";
    }
    o << "\n";
  }
  return o.str();
}

}  // namespace legcal::eval
