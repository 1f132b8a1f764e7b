#include "legcal/host/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace legcal::host {

namespace {

nlohmann::ordered_json vec(const Vec3<double>& v) {
  return nlohmann::ordered_json::array({v.x(), v.y(), v.z()});
}

nlohmann::ordered_json vec_or_null(const Vec3<double>& v) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (int i = 0; i < 3; ++i) {
    if (std::isfinite(v(i))) {
      j.push_back(v(i));
    } else {
      j.push_back(nullptr);  // JSON has no infinity: null means "not observable"
    }
  }
  return j;
}

nlohmann::ordered_json finite_or_null(double x) {
  return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json(nullptr);
}

constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

nlohmann::ordered_json joint_heading_json(const calib::JointHeading<double>& h) {
  if (!h.estimated) {
    return {{"estimated", false}};
  }
  return {{"estimated", true},
          {"applied", h.applied},
          {"psi_deg", h.psi_rad * kDegPerRad},
          {"sigma_deg", h.sigma_rad * kDegPerRad},
          {"determined", h.determined},
          {"significant", h.significant},
          {"rms_given_mps2", std::sqrt(h.cost_given / std::max(1.0, static_cast<double>(h.rows)))},
          {"rms_best_mps2", std::sqrt(h.cost_best / std::max(1.0, static_cast<double>(h.rows)))}};
}

const char* differentiator_name(calib::Differentiator d) {
  return d == calib::Differentiator::kFivePoint ? "five-point" : "savitzky-golay";
}

nlohmann::ordered_json offset_json(const OffsetSearch& s) {
  return {{"estimated", s.estimated},
          {"at_bound", s.at_bound},
          {"applied_shift_ms", 1e3 * s.offset_s},
          {"cost_zero_mps2_sq", s.cost_zero},
          {"cost_best_mps2_sq", s.cost_best}};
}

}  // namespace

nlohmann::ordered_json preprocessing_json(const PreprocessReport& r, const AdaptOptions& o) {
  nlohmann::ordered_json scores = nlohmann::ordered_json::array();
  for (const WindowScore& s : r.scores) {
    scores.push_back({{"sg_window_s", s.window_s},
                      {"score_mps2_sq", std::isfinite(s.score_mps2_sq) ? nlohmann::ordered_json(s.score_mps2_sq)
                                                                       : nlohmann::ordered_json(nullptr)},
                      {"hip_mps2_sq", s.hip_mps2_sq},
                      {"knee_mps2_sq", s.knee_mps2_sq}});
  }
  nlohmann::ordered_json j;
  j["sg_window_s"] = r.window_s;
  j["window_criterion"] = r.window_criterion;
  if (!r.window_note.empty()) {
    j["window_note"] = r.window_note;
  }
  j["cv_blocks"] = o.cv_blocks;
  j["cv_trim_fraction"] = o.cv_trim_fraction;
  j["window_scores"] = scores;
  j["time_offsets"] = {
      {"max_ms", 1e3 * o.max_time_offset_s}, {"A_vs_B", offset_json(r.offset_a)}, {"C_vs_B", offset_json(r.offset_c)}};
  if (!r.offset_note.empty()) {
    j["time_offsets"]["note"] = r.offset_note;
  }
  j["impacts"] = {{"excluded", r.impacts_excluded},
                  {"impact_samples", r.impact_samples},
                  {"excluded_frames", r.excluded_frames},
                  {"jerk_threshold_mps3", r.impact_jerk_threshold_mps3}};
  return j;
}

nlohmann::ordered_json result_to_json(const PipelineResult<double>& p, const PipelineOptions<double>& options) {
  const calib::CalibResult<double>& r = p.result;
  nlohmann::ordered_json j;
  j["method"] = calib::to_string(r.method);
  j["status"] = p.window_problem != WindowProblem::kNone ? to_string(p.window_problem) : calib::to_string(r.status);
  if (p.window_problem != WindowProblem::kNone) {
    j["status_message"] = p.window_problem_message;
  }
  j["solver_status"] = solver::to_string(r.solver_status);
  j["l_mA"] = vec(r.lever.l_ma_m);
  j["l_mB"] = vec(r.lever.l_mb_m);
  j["l_nB"] = vec(r.lever.l_nb_m);
  j["l_nC"] = vec(r.lever.l_nc_m);
  j["std"] = {{"l_mA", vec_or_null(r.std_m.l_ma_m)},
              {"l_mB", vec_or_null(r.std_m.l_mb_m)},
              {"l_nB", vec_or_null(r.std_m.l_nb_m)},
              {"l_nC", vec_or_null(r.std_m.l_nc_m)}};
  {
    auto stacked = [](const VecN<double, 12>& v) {
      nlohmann::ordered_json out = nlohmann::ordered_json::array();
      for (int i = 0; i < 12; ++i) {
        out.push_back(std::isfinite(v(i)) ? nlohmann::ordered_json(v(i)) : nlohmann::ordered_json(nullptr));
      }
      return out;
    };
    // The parts of "std" (calib/uncertainty.hpp): the score scatter (t-scaled), the coherent-misfit term at
    // fraction 1, the white-noise Fisher sigma; stacked l_mA, l_mB, l_nB, l_nC.
    j["uncertainty"] = {{"method", "block_score_sandwich"},
                        {"valid", r.uncertainty_ok},
                        {"blocks", r.uncertainty_blocks},
                        {"block_s", options.calib.uncertainty.block_s},
                        {"model_floor_m", options.calib.uncertainty.model_floor_m},
                        {"coherent_fraction", options.calib.uncertainty.coherent_fraction},
                        {"white_misfit_mps2", options.calib.uncertainty.white_misfit_mps2},
                        {"scatter_std_m", stacked(r.std_sandwich_m_stacked)},
                        {"coherent_std_m", stacked(r.std_coherent_m_stacked)},
                        {"fisher_std_m", stacked(r.std_fisher_m.stacked())}};
  }
  auto joint_gate = [](const calib::JointGate<double>& g) {
    nlohmann::ordered_json o;
    o["verdict"] = calib::to_string(g.verdict);
    o["reason"] = calib::to_string(g.reason);
    o["hint"] = calib::to_string(g.hint);
    o["accuracy_2sigma_m"] = std::isfinite(g.accuracy_2sigma_m) ? nlohmann::ordered_json(g.accuracy_2sigma_m)
                                                                : nlohmann::ordered_json(nullptr);
    o["halves_z"] = g.halves_z;
    o["orientation_gyro_mismatch"] = g.orientation_gyro_mismatch;
    o["rate_rms_rad_s"] = g.rate_rms_rad_s;
    o["axis_spread"] = g.axis_spread;
    return o;
  };
  j["gate"] = {{"ok", p.gate.ok()},
               {"max_2sigma_m", options.gate.max_2sigma_m},
               {"thigh_length_m", p.gate.thigh_length_m},
               {"hip", joint_gate(p.gate.hip)},
               {"knee", joint_gate(p.gate.knee)}};
  j["hip_axis_B"] = vec(r.hip_axis_b);
  j["knee_axis_B"] = vec(r.knee_axis_b);
  j["knee_axis_C"] = vec(r.knee_axis_c);
  j["excitation"] = {{"hip", r.excitation_hip}, {"knee", r.excitation_knee}};
  j["iterations"] = r.iterations;
  j["initial_cost"] = r.initial_cost;
  j["final_cost"] = r.final_cost;
  j["residual_rms"] = r.residual_rms;
  j["knee"] = {{"model", r.knee_is_hinge ? "hinge" : "spherical"},
               {"hinge_fraction", r.knee_hinge_fraction},
               {"convention", r.hinge_convention_applied ? "closest_point" : "none"},
               {"along_axis_shift_m", r.knee_along_axis_shift_m},
               {"along_axis", calib::to_string(r.knee_along_axis)},
               {"along_axis_sigma_m", finite_or_null(r.knee_along_axis_sigma_m)},
               {"along_axis_data_weight", r.knee_along_axis_weight},
               {"along_axis_prior_m", options.calib.along_axis_prior_m}};
  // Orientations: how well each IMU's orientation integrates its gyro, and each joint's relative heading.
  j["orientation"] = {
      {"gyro_mismatch", r.orientation_check.checked ? nlohmann::ordered_json::array({r.orientation_check.mismatch[0],
                                                                                     r.orientation_check.mismatch[1],
                                                                                     r.orientation_check.mismatch[2]})
                                                    : nlohmann::ordered_json(nullptr)},
      {"max_gyro_mismatch", options.calib.max_orientation_gyro_mismatch},
      {"fallback", r.orientation_fallback ? "seel-corrected" : "none"},
      {"heading_mode", calib::to_string(options.calib.heading.mode)},
      {"heading", {{"hip", joint_heading_json(r.heading.hip)}, {"knee", joint_heading_json(r.heading.knee)}}}};
  j["axes_source"] = {
      {"hip", r.hip_axis_estimated ? (r.hip_axis_from_isolation ? "isolation_phase" : "whole_window") : "given"},
      {"knee", r.knee_axis_estimated ? (r.knee_axis_from_isolation ? "isolation_phase" : "whole_window") : "given"}};
  // What the sensor-error model (auto) estimated alongside the lever arms; zeros for the other methods.
  j["sensor_errors"] = {
      {"acc_bias_mps2",
       {{"A", vec(r.acc_bias_mps2[0])}, {"B", vec(r.acc_bias_mps2[1])}, {"C", vec(r.acc_bias_mps2[2])}}},
      {"hip_rotation_error_max_deg", r.hip_rotation_error_max_rad * 180.0 / 3.14159265358979},
      {"knee_rotation_error_max_deg", r.knee_rotation_error_max_rad * 180.0 / 3.14159265358979}};
  const auto& o = r.observability;
  nlohmann::ordered_json weakest = nlohmann::ordered_json::array();
  for (const auto& t : observability::main_terms<double, 12>(o.weakest_direction())) {
    if (t.index >= 0) {
      weakest.push_back({{"param", kLeverArmParamNames[static_cast<std::size_t>(t.index)]}, {"weight", t.weight}});
    }
  }
  j["observability"] = {
      {"rank", o.rank},
      {"condition_number", std::isfinite(o.condition_number) ? nlohmann::ordered_json(o.condition_number)
                                                             : nlohmann::ordered_json(nullptr)},
      {"fim_eigenvalues", std::vector<double>(o.eigenvalues.data(), o.eigenvalues.data() + 12)},
      {"weakest_direction", weakest}};
  j["window"] = {{"input_frames", p.input_frames},
                 {"input_rate_hz", p.input_rate_hz},
                 {"solver_frames", r.frames},
                 {"solver_rate_hz", p.solver_rate_hz},
                 {"differentiator", differentiator_name(p.preprocess.differentiator)},
                 {"sg_window_s", p.preprocess.sg_window_s},
                 {"orientation_source", p.orientation_fused ? "fusion_9d" : "recording"}};
  j["preprocessing"] = preprocessing_json(p.preprocessing, options.adapt);
  return j;
}

std::string gate_summary(const calib::GateResult<double>& g) {
  std::string out;
  char buf[320];
  const struct {
    const char* name;
    const calib::JointGate<double>& j;
  } joints[] = {{"hip", g.hip}, {"knee", g.knee}};
  for (const auto& jt : joints) {
    std::snprintf(buf, sizeof buf, "  %-4s %s", jt.name, calib::to_string(jt.j.verdict));
    out += buf;
    if (std::isfinite(jt.j.accuracy_2sigma_m)) {
      std::snprintf(buf, sizeof buf, " (worst 2-sigma %.1f mm)", 1e3 * jt.j.accuracy_2sigma_m);
      out += buf;
    }
    if (jt.j.reason != calib::GateReason::kNone) {
      out += std::string(": ") + calib::to_string(jt.j.reason);
      if (jt.j.reason == calib::GateReason::kThighLength) {
        std::snprintf(buf, sizeof buf, " (thigh %.3f m)", g.thigh_length_m);
        out += buf;
      } else if (jt.j.reason == calib::GateReason::kHalvesDisagree) {
        std::snprintf(buf, sizeof buf, " (%.1f sigma)", jt.j.halves_z);
        out += buf;
      }
    }
    if (jt.j.hint != calib::MotionHint::kNone) {
      out += std::string("; ") + calib::to_string(jt.j.hint);
    }
    out += "\n";
  }
  return out;
}

std::string result_summary(const PipelineResult<double>& p) {
  const calib::CalibResult<double>& r = p.result;
  std::ostringstream s;
  char buf[200];
  if (p.window_problem != WindowProblem::kNone) {
    std::snprintf(buf, sizeof buf, "method %s: %s (not solved: %s)\n", calib::to_string(r.method),
                  to_string(p.window_problem), p.window_problem_message.c_str());
    s << buf;
    return s.str();
  }
  std::snprintf(buf, sizeof buf, "method %s: %s (solver %s, %d iterations, residual rms %.4g m/s^2)\n",
                calib::to_string(r.method), calib::to_string(r.status), solver::to_string(r.solver_status),
                r.iterations, r.residual_rms);
  s << buf;
  const PreprocessReport& pp = p.preprocessing;
  std::snprintf(buf, sizeof buf, "  preprocessing: Savitzky-Golay %.3g s (%s), shifts A %+.1f ms, C %+.1f ms%s\n",
                pp.window_s, pp.window_criterion.c_str(), 1e3 * pp.offset_a.offset_s, 1e3 * pp.offset_c.offset_s,
                pp.impacts_excluded ? ", impact frames left out" : "");
  s << buf;
  s << gate_summary(p.gate);
  if (p.orientation_fused) {
    s << "  orientations: computed by the 9D fusion (the recording has none)\n";
  }
  if (r.orientation_fallback || r.status == calib::CalibStatus::kOrientationContradictsGyro) {
    std::snprintf(buf, sizeof buf,
                  "  orientations contradict the gyros (rate mismatch A %.2f, B %.2f, C %.2f): not used%s\n",
                  r.orientation_check.mismatch[0], r.orientation_check.mismatch[1], r.orientation_check.mismatch[2],
                  r.orientation_fallback ? ", seel-corrected ran instead" : "");
    s << buf;
  }
  const struct {
    const char* name;
    const calib::JointHeading<double>& h;
  } headings[] = {{"hip", r.heading.hip}, {"knee", r.heading.knee}};
  for (const auto& jh : headings) {
    if (jh.h.estimated) {
      std::snprintf(buf, sizeof buf, "  %s relative heading %+.1f +- %.1f deg: %s\n", jh.name,
                    jh.h.psi_rad * kDegPerRad, jh.h.sigma_rad * kDegPerRad,
                    jh.h.applied       ? "corrected (the orientations' heading contradicts the joint constraint)"
                    : !jh.h.determined ? "weakly determined, orientations used as given"
                                       : "consistent with the orientations");
      s << buf;
    }
  }
  const struct {
    const char* name;
    const Vec3<double>& l;
    const Vec3<double>& sd;
  } rows[] = {{"l_mA", r.lever.l_ma_m, r.std_m.l_ma_m},
              {"l_mB", r.lever.l_mb_m, r.std_m.l_mb_m},
              {"l_nB", r.lever.l_nb_m, r.std_m.l_nb_m},
              {"l_nC", r.lever.l_nc_m, r.std_m.l_nc_m}};
  for (const auto& row : rows) {
    std::snprintf(buf, sizeof buf, "  %s = [%+8.4f %+8.4f %+8.4f] m   +-2 sigma [%.1f %.1f %.1f] mm  (%s)\n", row.name,
                  row.l.x(), row.l.y(), row.l.z(), 2e3 * row.sd.x(), 2e3 * row.sd.y(), 2e3 * row.sd.z(),
                  row.name[2] == 'm' ? calib::to_string(p.gate.hip.verdict) : calib::to_string(p.gate.knee.verdict));
    s << buf;
  }
  std::snprintf(buf, sizeof buf, "  excitation: hip %.2f, knee %.2f (1.00 = every direction known to 5 mm)\n",
                r.excitation_hip, r.excitation_knee);
  s << buf;
  std::snprintf(buf, sizeof buf, "  knee: %s, hinge fraction %.3f, along-axis component %s (data weight %.2f)\n",
                r.knee_is_hinge ? "hinge" : "3-DOF", r.knee_hinge_fraction, calib::to_string(r.knee_along_axis),
                r.knee_along_axis_weight);
  s << buf;
  return s.str();
}

bool parse_axis(const std::string& text, Vec3<double>* out) {
  double v[3];
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &tail) != 3) {
    return false;
  }
  const Vec3<double> a(v[0], v[1], v[2]);
  if (!a.allFinite() || a.norm() < 1e-9) {
    return false;
  }
  *out = a.normalized();
  return true;
}

}  // namespace legcal::host
