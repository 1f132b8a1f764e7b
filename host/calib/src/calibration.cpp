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

const char* differentiator_name(calib::Differentiator d) {
  return d == calib::Differentiator::kFivePoint ? "five-point" : "savitzky-golay";
}

}  // namespace

const char* to_string(OrientationSource s) noexcept {
  switch (s) {
    case OrientationSource::kAuto: return "auto";
    case OrientationSource::kRecording: return "recording";
    case OrientationSource::kSmoothed: return "smoothed";
  }
  return "unknown";
}

nlohmann::ordered_json result_to_json(const PipelineResult<double>& p, const PipelineOptions<double>& options) {
  const calib::CalibResult<double>& r = p.result;
  nlohmann::ordered_json j;
  j["method"] = calib::to_string(r.method);
  j["status"] = calib::to_string(r.status);
  j["solver_status"] = solver::to_string(r.solver_status);
  j["l_mA"] = vec(r.lever.l_ma_m);
  j["l_mB"] = vec(r.lever.l_mb_m);
  j["l_nB"] = vec(r.lever.l_nb_m);
  j["l_nC"] = vec(r.lever.l_nc_m);
  j["std"] = {{"l_mA", vec_or_null(r.std_m.l_ma_m)},
              {"l_mB", vec_or_null(r.std_m.l_mb_m)},
              {"l_nB", vec_or_null(r.std_m.l_nb_m)},
              {"l_nC", vec_or_null(r.std_m.l_nc_m)}};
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
               {"along_axis_shift_m", r.knee_along_axis_shift_m}};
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
  j["window"] = {
      {"input_frames", p.input_frames},
      {"input_rate_hz", p.input_rate_hz},
      {"solver_frames", r.frames},
      {"solver_rate_hz", p.solver_rate_hz},
      {"differentiator", differentiator_name(options.preprocess.differentiator)},
      {"sg_window_s", options.preprocess.sg_window_s},
      {"orientation_source", p.orientation_source},
      {"orientation_requested", to_string(options.orientation)},
      {"mag_disturbed_samples",
       {{"A", p.mag_disturbed_samples[0]}, {"B", p.mag_disturbed_samples[1]}, {"C", p.mag_disturbed_samples[2]}}}};
  return j;
}

std::string result_summary(const PipelineResult<double>& p) {
  const calib::CalibResult<double>& r = p.result;
  std::ostringstream s;
  char buf[200];
  std::snprintf(buf, sizeof buf, "method %s: %s (solver %s, %d iterations, residual rms %.4g m/s^2)\n",
                calib::to_string(r.method), calib::to_string(r.status), solver::to_string(r.solver_status),
                r.iterations, r.residual_rms);
  s << buf;
  if (p.orientation_fused) {
    s << "  orientations: " << p.orientation_source << " (window smoother from the raw data)\n";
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
    std::snprintf(buf, sizeof buf, "  %s = [%+8.4f %+8.4f %+8.4f] m   1-sigma [%.1f %.1f %.1f] mm\n", row.name,
                  row.l.x(), row.l.y(), row.l.z(), 1e3 * row.sd.x(), 1e3 * row.sd.y(), 1e3 * row.sd.z());
    s << buf;
  }
  std::snprintf(buf, sizeof buf, "  excitation: hip %.2f, knee %.2f (1.00 = every direction known to 5 mm)\n",
                r.excitation_hip, r.excitation_knee);
  s << buf;
  std::snprintf(buf, sizeof buf, "  knee: %s, hinge fraction %.3f, along-axis convention %s\n",
                r.knee_is_hinge ? "hinge" : "3-DOF", r.knee_hinge_fraction,
                r.hinge_convention_applied ? "applied (closest point)" : "not applied");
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
