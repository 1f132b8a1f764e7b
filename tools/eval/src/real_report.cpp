// The report of `legcal-lab eval --real`: real_recordings.md (tables) and real_results.json (every window).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "legcal/eval/real.hpp"
#include "legcal/io/file.hpp"

namespace legcal::eval {
namespace {

using json = nlohmann::ordered_json;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

/// A number in metres as centimetres, "-" for null.
std::string cm(const json& v, const char* f = "%.1f") {
  return v.is_number() ? fmt(f, 100.0 * v.get<double>()) : "-";
}
std::string num(const json& v, const char* f = "%.2f") {
  return v.is_number() ? fmt(f, v.get<double>()) : "-";
}
std::string pct(const json& v) {
  return v.is_number() ? fmt("%.0f %%", 100.0 * v.get<double>()) : "-";
}

std::string short_status(const json& s) {
  const std::string t = s.get<std::string>();
  if (t == "ok") {
    return "ok";
  }
  if (t == "insufficient_excitation") {
    return "exc";
  }
  if (t == "axis_estimation_failed") {
    return "axis";
  }
  if (t == "no_convergence") {
    return "conv";
  }
  if (t.rfind("error", 0) == 0) {
    return "err";
  }
  return t;
}

const char* variant_text(const std::string& recording, const std::string& v) {
  if (v == "none") {
    return "none (Seel's norm model needs none)";
  }
  if (v == "sensor") {
    return recording == "qmt-full-body" ? "sensor (the file's quat turned into each sensor's frame)"
                                        : "sensor (the NGIMUs' own on-board orientation)";
  }
  if (v == "file") {
    return "file (the file's quat as stored: a segment frame)";
  }
  if (v == "fusion9d") {
    return "fusion9d (legcal's 9D fusion from the magnetometer)";
  }
  if (v == "heading") {
    return "heading (sensor, each joint's relative heading set to the 1-D search's best in that window)";
  }
  return "?";
}

void summary_table(std::ostringstream& md, const std::string& name, const json& summary) {
  md << "| orientation | method | SG window (s) | left thigh, ok: median [range] (ok/windows) | right thigh, ok | "
        "left - right | left thighs all windows: median [range] | right, all | repeatability left / right: ok pairs "
        "within 2 sigma (pairs), median z | stated 1-sigma of the thigh, median ok (L / R) |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const json& s : summary) {
    const json& l = s["left"];
    const json& r = s["right"];
    auto ok_cell = [](const json& x) {
      std::string c = cm(x["thigh_median_ok_m"]);
      if (x["thigh_range_ok_m"].is_array()) {
        c += " [" + cm(x["thigh_range_ok_m"][0]) + "-" + cm(x["thigh_range_ok_m"][1]) + "]";
      }
      return c + " cm (" + std::to_string(x["ok"].get<int>()) + "/" + std::to_string(x["windows"].get<int>()) + ")";
    };
    auto all_cell = [](const json& x) {
      std::string c = cm(x["thigh_median_all_m"]);
      if (x["thigh_range_all_m"].is_array()) {
        c += " [" + cm(x["thigh_range_all_m"][0]) + "-" + cm(x["thigh_range_all_m"][1]) + "]";
      }
      return c + " cm";
    };
    auto rep = [](const json& x) {
      const json& k = x["repeatability_ok"];
      return pct(k["thigh_within_2sigma"]) + " (" + std::to_string(k["thigh_pairs"].get<int>()) + "), " +
             num(k["thigh_median_z"], "%.1f");
    };
    md << "| " << s["orientation"].get<std::string>() << " | " << s["method"].get<std::string>() << " | "
       << (s["sg_default"].get<bool>() ? std::string("chosen per window (default)") : num(s["sg_window_s"])) << " | "
       << ok_cell(l) << " | " << ok_cell(r) << " | " << cm(s["left_minus_right_ok_m"]) << " cm | " << all_cell(l)
       << " | " << all_cell(r) << " | " << rep(l) << " / " << rep(r) << " | " << cm(l["thigh_std_median_ok_m"], "%.2f")
       << " / " << cm(r["thigh_std_median_ok_m"], "%.2f") << " cm |\n";
  }
  md << "\n";
  static_cast<void>(name);
}

struct Column {
  std::string orientation;
  std::string method;
  std::string sg;  ///< the SG window as written in the JSON
};

std::string column_key(const json& w) {
  return w["orientation"].get<std::string>() + "|" + w["method"].get<std::string>() + "|" + w["sg_window_s"].dump();
}

void window_table(std::ostringstream& md, const json& windows, const std::string& leg,
                  const std::vector<Column>& columns, bool show_sg) {
  // rows: windows in order of appearance; columns: (orientation, method)
  std::vector<json> spans;
  std::map<std::string, const json*> cell;
  for (const json& w : windows) {
    if (w["leg"] != leg) {
      continue;
    }
    const std::string span = w["window"].dump();
    bool seen = false;
    for (const json& s : spans) {
      seen = seen || s.dump() == span;
    }
    if (!seen) {
      spans.push_back(w["window"]);
    }
    cell[span + "|" + column_key(w)] = &w;
  }
  md << "| " << leg << " leg, window (s) | motion B/C (rad/s) |";
  for (const Column& c : columns) {
    md << " " << c.method << " (" << c.orientation << (show_sg ? ", SG " + c.sg + " s" : std::string()) << ") |";
  }
  md << "\n|---|---|";
  for (std::size_t i = 0; i < columns.size(); ++i) {
    md << "---|";
  }
  md << "\n";
  for (const json& s : spans) {
    md << "| " << fmt("%.1f", s["from_s"].get<double>()) << "-" << fmt("%.1f", s["to_s"].get<double>()) << " |";
    bool motion = false;
    for (const Column& c : columns) {
      const auto it = cell.find(s.dump() + "|" + c.orientation + "|" + c.method + "|" + c.sg);
      if (it == cell.end()) {
        if (!motion) {
          md << " - |";
          motion = true;
        }
        md << " - |";
        continue;
      }
      const json& w = *it->second;
      if (!motion) {
        md << " " << num(w["motion_rms_rad_s"]["B"], "%.1f") << "/" << num(w["motion_rms_rad_s"]["C"], "%.1f") << " |";
        motion = true;
      }
      md << " " << cm(w["thigh_m"]) << " +- " << cm(w["thigh_std_m"], "%.2f") << " " << short_status(w["status"])
         << ", hf " << num(w["knee"]["hinge_fraction"]) << " |";
    }
    md << "\n";
  }
  md << "\n";
}

void orientation_table(std::ostringstream& md, const json& checks, bool has_file) {
  if (has_file) {
    md << "| IMU | frame rotation found (deg) | gyro rms (rad/s) | file's quat vs gyro: rate error rms (rad/s), "
          "angle over 0.1 s / 1 s (deg) | gravity at rest, file's quat: tilt from up (deg) | sensor orientation "
          "vs gyro: rate error, angle 0.1 s / 1 s | gravity at rest, sensor: tilt (deg) |\n";
    md << "|---|---|---|---|---|---|---|\n";
    for (const json& c : checks) {
      md << "| " << c["imu"].get<std::string>() << " | " << num(c["frame_rotation_deg"], "%.1f") << " | "
         << num(c["sensor"]["gyro_rms_rad_s"]) << " | " << num(c["file"]["rate_error_rms_rad_s"]) << ", "
         << num(c["file"]["angle_error_rms_deg_100ms"], "%.1f") << " / "
         << num(c["file"]["angle_error_rms_deg_1s"], "%.1f") << " | "
         << num(c["gravity_at_rest_file"]["tilt_from_up_deg"], "%.1f") << " | "
         << num(c["sensor"]["rate_error_rms_rad_s"]) << ", " << num(c["sensor"]["angle_error_rms_deg_100ms"], "%.2f")
         << " / " << num(c["sensor"]["angle_error_rms_deg_1s"], "%.2f") << " | "
         << num(c["gravity_at_rest_sensor"]["tilt_from_up_deg"], "%.1f") << " |\n";
    }
  } else {
    md << "| IMU | gyro rms (rad/s) | orientation vs gyro: rate error rms (rad/s), angle over 0.1 s / 1 s (deg) | "
          "gravity at rest: tilt from up (deg), samples |\n|---|---|---|---|\n";
    for (const json& c : checks) {
      md << "| " << c["imu"].get<std::string>() << " | " << num(c["sensor"]["gyro_rms_rad_s"]) << " | "
         << num(c["sensor"]["rate_error_rms_rad_s"]) << ", " << num(c["sensor"]["angle_error_rms_deg_100ms"], "%.2f")
         << " / " << num(c["sensor"]["angle_error_rms_deg_1s"], "%.2f") << " | "
         << num(c["gravity_at_rest_sensor"]["tilt_from_up_deg"], "%.1f") << ", "
         << c["gravity_at_rest_sensor"]["samples"].get<int>() << " |\n";
    }
  }
  md << "\n";
}

void heading_table(std::ostringstream& md, const json& ana, std::size_t k) {
  md << "| leg | window (s) | hip: best relative heading (deg), residual rms at 0 -> best (m/s^2), drop, halves "
        "(deg) | knee: the same | timing: best shift of B vs A / C vs B (ms), rms at 0 -> best |\n";
  md << "|---|---|---|---|---|\n";
  for (const json& entry : ana) {
    const json& a = entry["by_preprocessing"][k];
    const json& h = a["heading"];
    md << "| " << entry["leg"].get<std::string>() << " | " << fmt("%.1f", entry["window"]["from_s"].get<double>())
       << "-" << fmt("%.1f", entry["window"]["to_s"].get<double>()) << " |";
    for (const char* joint : {"hip", "knee"}) {
      if (!h.contains(joint)) {
        md << " - |";
        continue;
      }
      const json& j = h[joint];
      md << " " << num(j["psi_deg"], "%.1f") << ", " << num(j["rms0_mps2"]) << " -> " << num(j["rms_best_mps2"]) << ", "
         << pct(j["rms_drop"]) << ", " << num(j["first_half_psi_deg"], "%.0f") << " / "
         << num(j["second_half_psi_deg"], "%.0f") << " |";
    }
    const json& t = a["timing"];
    if (t.contains("hip")) {
      md << " " << num(t["hip"]["best_shift_ms"], "%.0f") << " / " << num(t["knee"]["best_shift_ms"], "%.0f") << ", "
         << num(t["hip"]["rms_at_zero_mps2"]) << " -> " << num(t["hip"]["rms_at_best_mps2"]) << " / "
         << num(t["knee"]["rms_at_zero_mps2"]) << " -> " << num(t["knee"]["rms_at_best_mps2"]) << " |\n";
    } else {
      md << " - |\n";
    }
  }
  md << "\n";
}

void targets_table(std::ostringstream& md, const json& targets) {
  md << "| method | check | measured | required | |\n|---|---|---|---|---|\n";
  for (const json& t : targets) {
    std::string m = t["measured"].is_number_float() ? fmt("%.3f", t["measured"].get<double>()) : t["measured"].dump();
    md << "| " << t["method"].get<std::string>() << " | " << t["what"].get<std::string>() << " | " << m << " | "
       << t["required"].get<std::string>() << " | " << (t["pass"].get<bool>() ? "pass" : "FAIL") << " |\n";
  }
  md << "\n";
}

}  // namespace

std::string write_real_report(const json& results, const RealOptions& options) {
  std::ostringstream md;
  md << "# Real recordings: checks without optical truth\n\n";
  md << "Written by `legcal-lab eval --real DATA_DIR`. Thigh = hip-to-knee distance |l_mB - l_nB| (plausible "
        "0.33-0.50 m); its 1-sigma from the solution's covariance. Windows: "
     << results["meta"]["window_rule"].get<std::string>() << "; lengths";
  for (const json& l : results["meta"]["window_lengths_s"]) {
    md << " " << fmt("%.0f", l.get<double>());
  }
  md << " s. Repeatability: pairs of ok windows of one leg that share no sample; a pair agrees when the thighs "
        "differ by at most twice their combined stated 1-sigma; z = difference / combined 1-sigma. Elapsed "
     << fmt("%.0f", results["meta"]["elapsed_s"].get<double>()) << " s.\n\n";
  for (const auto& [name, r] : results["recordings"].items()) {
    md << "## " << name << "\n\n";
    if (r.contains("skipped")) {
      md << "Skipped: " << r["skipped"].get<std::string>() << ".\n\n";
      continue;
    }
    md << "### Orientations against the gyros\n\n";
    orientation_table(md, r["orientation_checks"], name == "qmt-full-body");
    md << "### Thigh per method and orientation source\n\n";
    md << "Orientation sources:";
    md << " " << variant_text(name, "none") << ";";
    for (const json& v : r["orientation_variants"]) {
      md << " " << variant_text(name, v.get<std::string>()) << ";";
    }
    md << "\n\n";
    summary_table(md, name, r["summary"]);
    md << "### Targets (orientation source `sensor`; Seel without orientation)\n\n";
    targets_table(md, r["targets"]);
    const json& ana = r["heading_and_timing"];
    for (std::size_t k = 0; !ana.empty() && k < ana[0]["by_preprocessing"].size(); ++k) {
      const json& pre = ana[0]["by_preprocessing"][k];
      md << "### Relative heading and timing, SG window " << num(pre["sg_window_s"])
         << (pre["sg_default"].get<bool>() ? " s (default)" : " s")
         << " (1-D search over each joint's relative heading; one IMU shifted in time)\n\n";
      heading_table(md, ana, k);
    }
    md << "### Every window, default smoothing (thigh +- stated 1-sigma in cm, status, knee hinge fraction)\n\n";
    std::vector<Column> by_source;
    std::vector<Column> by_sg;
    for (const json& s : r["summary"]) {
      const Column c{s["orientation"].get<std::string>(), s["method"].get<std::string>(), s["sg_window_s"].dump()};
      (s["sg_default"].get<bool>() ? by_source : by_sg).push_back(c);
      if (s["sg_default"].get<bool>() && (c.orientation == "sensor" || c.orientation == "none")) {
        by_sg.push_back(c);
      }
    }
    std::stable_sort(by_sg.begin(), by_sg.end(), [](const Column& a, const Column& b) { return a.method < b.method; });
    for (const char* leg : {"left", "right"}) {
      window_table(md, r["windows"], leg, by_source, false);
    }
    md << "### Every window against the smoothing (main orientation source)\n\n";
    for (const char* leg : {"left", "right"}) {
      window_table(md, r["windows"], leg, by_sg, true);
    }
  }
  std::string error;
  if (!io::write_text_file_atomic(options.out_dir + "/real_recordings.md", md.str(), &error)) {
    return error;
  }
  if (!io::write_text_file_atomic(options.out_dir + "/real_results.json", results.dump(1) + "\n", &error)) {
    return error;
  }
  return "";
}

std::vector<std::string> real_summary_lines(const json& results) {
  std::vector<std::string> out;
  for (const auto& [name, r] : results["recordings"].items()) {
    if (r.contains("skipped")) {
      out.push_back(name + ": skipped (" + r["skipped"].get<std::string>() + ")");
      continue;
    }
    for (const json& s : r["summary"]) {
      if ((s["orientation"] != "sensor" && s["orientation"] != "none") || !s["sg_default"].get<bool>()) {
        continue;
      }
      const json& l = s["left"];
      const json& rr = s["right"];
      out.push_back(name + " " + s["method"].get<std::string>() + ": thigh left " + cm(l["thigh_median_ok_m"]) +
                    " cm (" + std::to_string(l["ok"].get<int>()) + "/" + std::to_string(l["windows"].get<int>()) +
                    " ok), right " + cm(rr["thigh_median_ok_m"]) + " cm (" + std::to_string(rr["ok"].get<int>()) + "/" +
                    std::to_string(rr["windows"].get<int>()) + " ok), ok pairs within 2 sigma " +
                    pct(l["repeatability_ok"]["thigh_within_2sigma"]) + " / " +
                    pct(rr["repeatability_ok"]["thigh_within_2sigma"]));
    }
  }
  return out;
}

}  // namespace legcal::eval
