// report.md, results.json and the gnuplot figures of `legcal-lab eval`. Everything printed is computed from the
// results JSON, including the pass/fail of each acceptance target.
#include "legcal/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "legcal/eval/eval.hpp"
#include "legcal/eval/realistic.hpp"
#include "legcal/io/file.hpp"
#include "legcal/sim/simulator.hpp"
#include "realistic_report.hpp"
#include "trust_report.hpp"

namespace legcal::eval {
namespace {

using Json = nlohmann::ordered_json;

constexpr double kMm = 1e3;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::vector<double> column(const Json& runs, const char* key) {
  std::vector<double> v;
  for (const Json& r : runs) {
    v.push_back(r[key].get<double>());
  }
  return v;
}

bool write_text(const std::string& path, const std::string& text) {
  return io::write_text_file_atomic(path, text, nullptr);
}

const char* const kTypeKeys[2] = {"type1", "type2"};

using Target = TargetCheck;

struct ConditionInfo {
  const char* key;
  const char* title;
};
const ConditionInfo kConditions[4] = {
    {"paper", "paper simulation: white noise, true orientations"},
    {"mems", "consumer MEMS errors (noise, bias, scale), true orientations"},
    {"mems_drift", "consumer MEMS errors and 1 deg/min tilt drift + 2 deg heading offset"},
    {"mems_fused", "consumer MEMS errors, orientations from the hub filter (9D)"}};

std::vector<Target> evaluate_targets(const Json& res) {
  std::vector<Target> t;
  if (res.contains("realistic")) {
    t = realistic_targets(res["realistic"]);
  }
  if (!res.contains("fig5")) {
    return t;
  }
  const Json& f5 = res["fig5"];
  // Type 2: every estimator's median below 1 cm: the paper's condition is the target, the others are context.
  for (const ConditionInfo& ci : kConditions) {
    const std::string cond = ci.key;
    double worst = 0.0;
    std::string worst_name;
    for (const auto& [name, runs] : f5[cond]["type2"].items()) {
      const double m = percentile(column(runs, "rmse_m"), 50.0);
      if (m > worst) {
        worst = m;
        worst_name = name;
      }
    }
    Target tg{"type 2, " + cond + " condition: every method's median RMSE < 1 cm",
              "worst " + worst_name + ": " + fmt("%.2f", worst * kMm / 10.0) + " cm", "< 1 cm", worst < 0.01};
    tg.informational = cond != "paper";
    t.push_back(tg);
  }
  // Type 1: Seel against the relative-orientation methods, same pipeline.
  for (const char* pipe : {"paper", "legcal"}) {
    const std::string p = pipe;
    const double seel = percentile(column(f5["paper"]["type1"]["seel (" + p + ")"], "rmse_m"), 50.0);
    const double rel = percentile(column(f5["paper"]["type1"]["relative (" + p + ")"], "rmse_m"), 50.0);
    const double cpl = percentile(column(f5["paper"]["type1"]["coupled (" + p + ")"], "rmse_m"), 50.0);
    const double ratio = seel / std::max(rel, cpl);
    t.push_back(
        {"type 1, paper condition, " + p + " pipeline: Seel clearly worse than relative and coupled (median ratio)",
         fmt("%.1f", ratio) + "x (Seel " + fmt("%.2f", seel * kMm) + " mm, relative " + fmt("%.2f", rel * kMm) +
             " mm, coupled " + fmt("%.2f", cpl * kMm) + " mm)",
         ">= 2x", ratio >= 2.0});
  }
  // legcal's best with orientation errors.
  const std::vector<double> b1 = column(f5["mems_drift"]["type1"]["legcal best"], "rmse_m");
  const std::vector<double> b2 = column(f5["mems_drift"]["type2"]["legcal best"], "rmse_m");
  t.push_back({"legcal best, type 1, mems_drift (MEMS errors, 1 deg/min tilt drift, 2 deg heading): median",
               fmt("%.2f", percentile(b1, 50) * kMm) + " mm", "<= 3 mm", percentile(b1, 50) <= 0.003});
  t.push_back({"legcal best, type 1, same: 90th percentile", fmt("%.2f", percentile(b1, 90) * kMm) + " mm", "<= 6 mm",
               percentile(b1, 90) <= 0.006});
  t.push_back({"legcal best, type 2, mems_drift: median", fmt("%.2f", percentile(b2, 50) * kMm) + " mm", "<= 2 mm",
               percentile(b2, 50) <= 0.002});
  // Coupled from every start to one solution.
  for (const char* tk : kTypeKeys) {
    for (const char* name : {"coupled (paper)", "coupled (legcal)"}) {
      const Json& runs = res["fig6"][tk][name];
      std::size_t same = 0;
      for (const Json& r : runs) {
        if (r["status"] == "ok" && r["deviation_from_median_m"].get<double>() < 1e-3) {
          ++same;
        }
      }
      t.push_back({std::string(name) + ", " + tk + ": same solution from every random start",
                   std::to_string(same) + " of " + std::to_string(runs.size()), "all", same == runs.size()});
    }
  }
  return t;
}

std::string stats_cell(const std::vector<double>& v) {
  return fmt("%.2f", percentile(v, 50) * kMm) + " / " + fmt("%.2f", percentile(v, 90) * kMm) + " / " +
         fmt("%.1f", *std::max_element(v.begin(), v.end()) * kMm);
}

std::size_t not_ok(const Json& runs) {
  std::size_t n = 0;
  for (const Json& r : runs) {
    n += r["status"] != "ok" ? 1U : 0U;
  }
  return n;
}

// The paper's Table 1, rad^2/s^2 (math.md).
const double kPaperTable1[2][3][3] = {{{0.56, 0.51, 0.13}, {0.8, 0.53, 2.6}, {3.18, 1.56, 3.7}},
                                      {{3.45, 5.43, 1.67}, {3.62, 6.05, 7.29}, {7.89, 10.94, 13.38}}};

std::string table1_md(const Json& res) {
  std::ostringstream o;
  o << "| IMU | type 1 ours | type 1 paper | type 2 ours | type 2 paper |\n|---|---|---|---|---|\n";
  int within = 0;
  for (std::size_t s = 0; s < 3; ++s) {
    const std::string imu(1, io::kImuLetters[s]);
    o << "| " << imu;
    for (std::size_t t = 0; t < 2; ++t) {
      const Json& ours = res["table1"][kTypeKeys[t]][imu];
      std::string a;
      std::string b;
      for (std::size_t p = 0; p < 3; ++p) {
        const double v = ours[p].get<double>();
        const double ref = kPaperTable1[t][s][p];
        within += (v <= 2.0 * ref && v >= 0.5 * ref) ? 1 : 0;
        a += (p > 0 ? ", " : "") + fmt("%.2f", v);
        b += (p > 0 ? ", " : "") + fmt("%.2f", ref);
      }
      o << " | " << a << " | " << b;
    }
    o << " |\n";
  }
  o << "\n" << within << " of 18 entries within a factor of 2 of the paper's.\n";
  return o.str();
}

std::string fig5_md(const Json& res, const char* cond) {
  std::ostringstream o;
  o << "| estimator | type 1 median / p90 / max | not ok | type 1 3-D median | type 2 median / p90 / max | not ok | "
       "type 2 3-D median |\n|---|---|---|---|---|---|---|\n";
  for (const auto& [name, runs1] : res["fig5"][cond]["type1"].items()) {
    const Json& runs2 = res["fig5"][cond]["type2"][name];
    o << "| " << name << " | " << stats_cell(column(runs1, "rmse_m")) << " | " << not_ok(runs1) << " | "
      << fmt("%.2f", percentile(column(runs1, "rmse_3d_m"), 50) * kMm) << " | " << stats_cell(column(runs2, "rmse_m"))
      << " | " << not_ok(runs2) << " | " << fmt("%.2f", percentile(column(runs2, "rmse_3d_m"), 50) * kMm) << " |\n";
  }
  return o.str();
}

std::string fig4_md(const Json& res) {
  std::ostringstream o;
  o << "| mounting | seel (paper) | relative (paper) | seel (legcal) | relative (legcal) |\n|---|---|---|---|---|\n";
  int k = 1;
  for (const Json& row : res["fig4"]) {
    o << "| " << k++;
    for (const auto& [name, e] : row.items()) {
      o << " | " << fmt("%.2f", e["rmse_m"].get<double>() * kMm);
    }
    o << " |\n";
  }
  return o.str();
}

std::string fig6_md(const Json& res) {
  std::ostringstream o;
  o << "| type | estimator | ok | same solution (< 1 mm) | final error median / max [mm] | iterations median / max "
       "|\n|---|---|---|---|---|---|\n";
  for (std::size_t t = 0; t < 2; ++t) {
    for (const auto& [name, runs] : res["fig6"][kTypeKeys[t]].items()) {
      if (!runs.is_array() || runs.empty() || !runs[0].is_object()) {
        continue;  // the truth entries
      }
      std::size_t ok = 0;
      std::size_t same = 0;
      for (const Json& r : runs) {
        ok += r["status"] == "ok" ? 1U : 0U;
        same += r["deviation_from_median_m"].get<double>() < 1e-3 ? 1U : 0U;
      }
      const std::vector<double> err = column(runs, "rmse_m");
      const std::vector<double> it = column(runs, "iterations");
      o << "| " << t + 1 << " | " << name << " | " << ok << "/" << runs.size() << " | " << same << "/" << runs.size()
        << " | " << fmt("%.2f", percentile(err, 50) * kMm) << " / "
        << fmt("%.1f", *std::max_element(err.begin(), err.end()) * kMm) << " | " << fmt("%.0f", percentile(it, 50))
        << " / " << fmt("%.0f", *std::max_element(it.begin(), it.end())) << " |\n";
    }
  }
  return o.str();
}

// ---- plots ----

bool have_gnuplot() {
  return std::system("command -v gnuplot >/dev/null 2>&1") == 0;
}

std::string quote_names(const std::vector<std::string>& names) {
  std::string x;
  for (std::size_t i = 0; i < names.size(); ++i) {
    x += (i > 0 ? ", " : "") + ("\"" + names[i] + "\" " + std::to_string(i + 1));
  }
  return x;
}

/// Writes one data file per group (columns = series, rows = runs) in millimetres, floored for the log axis.
std::string write_columns(const std::string& path, const std::vector<std::vector<double>>& cols) {
  std::ostringstream o;
  std::size_t rows = 0;
  for (const auto& c : cols) {
    rows = std::max(rows, c.size());
  }
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < cols.size(); ++c) {
      o << (c > 0 ? " " : "");
      if (r < cols[c].size()) {
        o << std::max(cols[c][r], 1e-3);
      } else {
        o << "NaN";
      }
    }
    o << "\n";
  }
  return write_text(path, o.str()) ? "" : "cannot write " + path;
}

std::string plot_common(const std::string& png, const std::string& title, const std::string& ylabel) {
  return "set terminal pngcairo size 1280,640 font ',10'\nset output '" + png + "'\nset title '" + title +
         "'\nset ylabel '" + ylabel +
         "'\nset style fill solid 0.35 border -1\nset style boxplot outliers pointtype 7\nset pointsize 0.4\n"
         "set style data boxplot\nset boxwidth 0.35\nset grid ytics\nset key top left\nset xtics rotate by -25\n";
}

std::string make_plots(const Json& res, const std::string& dir) {
  // Fig. 5, one figure per orientation condition.
  for (const ConditionInfo& ci : kConditions) {
    const char* cond = ci.key;
    std::vector<std::string> names;
    for (const auto& [name, runs] : res["fig5"][cond]["type1"].items()) {
      names.push_back(name);
    }
    for (std::size_t t = 0; t < 2; ++t) {
      std::vector<std::vector<double>> cols;
      for (const std::string& n : names) {
        std::vector<double> v = column(res["fig5"][cond][kTypeKeys[t]][n], "rmse_m");
        for (double& x : v) {
          x *= kMm;
        }
        cols.push_back(v);
      }
      const std::string e = write_columns(dir + "/fig5_" + cond + "_" + kTypeKeys[t] + ".dat", cols);
      if (!e.empty()) {
        return e;
      }
    }
    const std::string n = std::to_string(names.size());
    const std::string title = std::string("Fig. 5: RMSE (hip 3-D, knee perpendicular); ") + ci.title;
    const std::string gp =
        plot_common(std::string("fig5_") + cond + ".png", title, "RMSE [mm] (log)") + "set logscale y\nset xtics (" +
        quote_names(names) + ")\nset xrange [0.3:" + std::to_string(names.size()) + ".7]\nplot for [i=1:" + n +
        "] 'fig5_" + cond + "_type1.dat' using (i-0.2):i lc rgb '#1f77b4' title (i==1 ? 'type 1' : ''), for [i=1:" + n +
        "] 'fig5_" + cond + "_type2.dat' using (i+0.2):i lc rgb '#ff7f0e' title (i==1 ? 'type 2' : '')\n";
    if (!write_text(dir + "/fig5_" + cond + ".gp", gp)) {
      return "cannot write the gnuplot script";
    }
  }
  // Fig. 4: per mounting, points for each estimator.
  {
    std::ostringstream o;
    int k = 1;
    for (const Json& row : res["fig4"]) {
      o << k++;
      for (const auto& [name, e] : row.items()) {
        o << " " << std::max(e["rmse_m"].get<double>() * kMm, 1e-3);
      }
      o << "\n";
    }
    if (!write_text(dir + "/fig4.dat", o.str())) {
      return "cannot write fig4.dat";
    }
    const std::string gp =
        "set terminal pngcairo size 960,540 font ',10'\nset output 'fig4.png'\n"
        "set title 'Fig. 4: type 2, 10 mounting orientations, model (13) vs Seel (4)'\nset xlabel 'simulation "
        "number'\nset ylabel 'RMSE [mm]'\nset grid\nset key top left\nset xtics 1\n"
        "plot 'fig4.dat' using 1:2 with linespoints pt 7 title 'Seel, paper pipeline', '' using 1:3 with "
        "linespoints pt 5 title '(13), paper pipeline', '' using 1:4 with linespoints pt 6 title 'Seel, legcal "
        "pipeline', '' using 1:5 with linespoints pt 4 title '(13), legcal pipeline'\n";
    if (!write_text(dir + "/fig4.gp", gp)) {
      return "cannot write fig4.gp";
    }
  }
  // Fig. 6: final error and iterations per estimator and type.
  {
    std::vector<std::string> names;
    std::vector<std::vector<double>> err;
    std::vector<std::vector<double>> it;
    for (std::size_t t = 0; t < 2; ++t) {
      for (const auto& [name, runs] : res["fig6"][kTypeKeys[t]].items()) {
        if (!runs.is_array() || runs.empty() || !runs[0].is_object()) {
          continue;
        }
        names.push_back("type " + std::to_string(t + 1) + " " + name);
        std::vector<double> e = column(runs, "rmse_m");
        for (double& x : e) {
          x *= kMm;
        }
        err.push_back(e);
        it.push_back(column(runs, "iterations"));
      }
    }
    std::string e1 = write_columns(dir + "/fig6_error.dat", err);
    std::string e2 = write_columns(dir + "/fig6_iterations.dat", it);
    if (!e1.empty() || !e2.empty()) {
      return e1 + e2;
    }
    const std::string n = std::to_string(names.size());
    const std::string gp =
        "set terminal pngcairo size 1280,640 font ',10'\nset output 'fig6.png'\nset multiplot layout 1,2 title "
        "'Fig. 6: random initial values in a +-0.3 m box'\nset style fill solid 0.35 border -1\nset style boxplot "
        "outliers pointtype 7\nset pointsize 0.4\nset style data boxplot\nset boxwidth 0.5\nset grid ytics\nset xtics "
        "(" +
        quote_names(names) + ") rotate by -35\nset xrange [0.3:" + std::to_string(names.size()) +
        ".7]\nset logscale y\nset ylabel 'final RMSE [mm] (log)'\nplot for [i=1:" + n +
        "] 'fig6_error.dat' using (i):i notitle\nunset logscale y\nset ylabel 'iterations'\nplot for [i=1:" + n +
        "] 'fig6_iterations.dat' using (i):i notitle\nunset multiplot\n";
    if (!write_text(dir + "/fig6.gp", gp)) {
      return "cannot write fig6.gp";
    }
  }
  for (const char* script :
       {"fig4.gp", "fig5_paper.gp", "fig5_mems.gp", "fig5_mems_drift.gp", "fig5_mems_fused.gp", "fig6.gp"}) {
    const std::string cmd = "cd '" + dir + "' && gnuplot " + script + " 2>gnuplot.log";
    if (std::system(cmd.c_str()) != 0) {
      return std::string("gnuplot failed on ") + script + " (see " + dir + "/gnuplot.log)";
    }
  }
  return "";
}

}  // namespace

double percentile(std::vector<double> v, double p) {
  if (v.empty()) {
    return std::nan("");
  }
  std::sort(v.begin(), v.end());
  // Linear interpolation between closest ranks (numpy's default).
  const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

std::vector<TargetCheck> check_targets(const nlohmann::ordered_json& results) {
  std::vector<TargetCheck> out = evaluate_targets(results);
  out.erase(std::remove_if(out.begin(), out.end(), [](const TargetCheck& t) { return t.informational; }), out.end());
  return out;
}

std::string write_report(const nlohmann::ordered_json& res, const Options& opt) {
  const std::string& dir = opt.out_dir;
  if (!write_text(dir + "/results.json", res.dump(1) + "\n")) {
    return "cannot write " + dir + "/results.json";
  }
  const bool paper = res.contains("fig5");
  std::string plot_note;
  bool plotted = false;
  if (opt.plots && paper) {
    if (have_gnuplot()) {
      const std::string e = make_plots(res, dir);
      if (!e.empty()) {
        return e;
      }
      plotted = true;
    } else {
      plot_note = "gnuplot is not installed: no figures (tools/run installs gnuplot-nox).\n\n";
    }
  }
  bool coverage_plotted = false;
  if (opt.plots && res.contains("realistic") && have_gnuplot()) {
    const std::string e = write_coverage_plot(res["realistic"], dir);
    if (!e.empty()) {
      return e;
    }
    coverage_plotted = true;
  }
  std::ostringstream o;
  o << "# legcal-lab eval: lever-arm accuracy on the realistic condition and the paper's experiments\n\n";
  o << "Made by `legcal-lab eval" << (res.contains("command") ? res["command"].get<std::string>() : std::string())
    << "`.\n\n";
  if (res.contains("realistic")) {
    o << realistic_report_md(res["realistic"]) << "\n";
    if (res["realistic"].contains("trust")) {
      o << trust_report_md(res["realistic"]["trust"], coverage_plotted) << "\n";
    }
  }
  o << "## Targets\n\n| target | measured | required | |\n|---|---|---|---|\n";
  for (const Target& t : evaluate_targets(res)) {
    o << "| " << t.what << " | " << t.measured << " | " << t.required << " | "
      << (t.informational ? (t.pass ? "(met; context)" : "(not met; context)") : (t.pass ? "pass" : "**FAIL**"))
      << " |\n";
  }
  if (!paper) {
    if (!write_text(dir + "/report.md", o.str())) {
      return "cannot write " + dir + "/report.md";
    }
    return "";
  }
  const Json& m = res["meta"];
  o << "\n## The paper's experiments, reproduced and compared\n\n";
  o << m["configurations"].get<int>() << " configurations per motion type, " << m["fig4_mountings"].get<int>()
    << " mountings (Fig. 4), " << m["fig6_initials"].get<int>() << " initial values (Fig. 6), "
    << fmt("%.0f", m["duration_s"].get<double>()) << " s windows at " << fmt("%.0f", m["rate_hz"].get<double>())
    << " Hz (seed " << m["seed"].get<std::uint64_t>() << "), " << m["threads"].get<unsigned>() << " threads, "
    << fmt("%.1f", m["elapsed_s"].get<double>()) << " s.\n\n";
  o << "Conditions: *paper* = white noise only at the ICM-20948's noise densities and the true orientations (the "
       "paper's \"noisy synthetic measurements\"); *mems* = the full consumer-MEMS model of `legcal-lab simulate --noise "
       "mems` (ICM-20948 datasheet: white noise, bias, scale error, saturation) with true orientations; "
       "*mems_drift* = mems plus the orientation errors of a fusion filter: a tilt random walk of 1 deg per minute "
       "and a constant heading offset of 2 deg (1 sigma) per IMU; *mems_fused* = mems with the orientations "
       "computed by the hub's own 9D filter (common/fusion, default parameters) from the simulated gyro, "
       "accelerometer and magnetometer.\n\n";
  o << "Pipelines: *paper* = five-point difference of the raw gyro for alpha, decimation to 10 Hz (the paper's "
       "setup); *legcal* = Savitzky-Golay (cubic, 0.15 s) alpha with matched smoothing of gyro and accelerometer, "
       "full rate. Methods: seel = Seel's model (4)/(7); seel-corrected = the same plus the correction (12); "
       "relative = model (13); coupled = (13) + (15); legcal best = `legcal calibrate`'s default (`auto`: (13) "
       "with a Huber loss, estimating each accelerometer's bias and each joint's slowly varying relative-orientation "
       "error with the lever arms, calib/sensor_error_model.hpp).\n\n";
  o << "RMSE = root mean square over the four lever arms of the error, hip vectors in 3-D and knee vectors "
       "perpendicular to the knee axis (a hinge knee leaves the along-axis part unobservable, math.md). The 3-D "
       "columns measure the knee vectors against the truth's hinge convention (Seel's closest point) for a hinge "
       "knee and against the anatomical centre for a 3-DOF knee; seel-corrected applies (12) to a 3-DOF knee too, "
       "which is why its type 2 3-D error is large. All figures in mm unless stated.\n\n";
  o << "\n## Table 1: gyro variation among DOFs (rad^2/s^2, mean over the paper-condition windows)\n\n"
    << table1_md(res);
  for (const ConditionInfo& ci : kConditions) {
    o << "\n## Fig. 5, " << ci.key << " condition (" << ci.title << "): RMSE median / p90 / max [mm]\n\n"
      << fig5_md(res, ci.key);
    if (plotted) {
      o << "\n![Fig. 5, " << ci.key << "](fig5_" << ci.key << ".png)\n";
    }
  }
  o << "\n## Fig. 4: type 2, mountings at any in-plane angle, (13) vs Seel, RMSE [mm]\n\n" << fig4_md(res);
  if (plotted) {
    o << "\n![Fig. 4](fig4.png)\n";
  }
  o << "\n## Fig. 6: random initial values in a +-0.3 m box (true l_mA = [0.05, 0.09, 0.03], l_mB = [-0.17, 0.004, "
       "0.03]), mems condition\n\n"
    << "Seel's problem is non-convex; (13) is linear, so the coupled method's LM starts from the random value "
       "here, not from the closed form it uses by default.\n\n"
    << fig6_md(res);
  if (plotted) {
    o << "\n![Fig. 6](fig6.png)\n";
  }
  o << "\n" << plot_note;
  if (!write_text(dir + "/report.md", o.str())) {
    return "cannot write " + dir + "/report.md";
  }
  return "";
}

}  // namespace legcal::eval
