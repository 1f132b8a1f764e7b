// `legcal-lab eval --real`: the real recordings (qmt full-body, x-io lower-body) as checks without optical truth.
// Jobs (one window, one leg, one orientation source, one method) run on a small thread pool and write into their own
// result slots, so the output does not depend on the number of threads.
#include "legcal/eval/real.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>
#include <tuple>

#include "legcal/datasets/orientation_check.hpp"
#include "legcal/datasets/qmt.hpp"
#include "legcal/eval/real_heading.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/io/xio_import.hpp"

#ifndef LEGCAL_SOURCE_DIR
#define LEGCAL_SOURCE_DIR "."
#endif

namespace legcal::eval {
namespace {

using json = nlohmann::ordered_json;
constexpr double kPi = 3.14159265358979323846;
constexpr double kThighMin_m = 0.33;  // plausible hip-to-knee distance of an adult
constexpr double kThighMax_m = 0.50;
constexpr const char* kQmt = "qmt-full-body";
constexpr const char* kXio = "xio-lower-body";

calib::Method method_from_name(const std::string& name) {
  const std::pair<const char*, calib::Method> methods[] = {{"seel", calib::Method::kSeel},
                                                           {"seel-corrected", calib::Method::kSeelCorrected},
                                                           {"relative", calib::Method::kRelative},
                                                           {"coupled", calib::Method::kCoupled},
                                                           {"auto", calib::Method::kAuto}};
  for (const auto& [n, m] : methods) {
    if (name == n) {
      return m;
    }
  }
  return calib::Method::kAuto;
}

struct Window {
  double from_s = 0.0;
  double to_s = 0.0;
  [[nodiscard]] double length_s() const { return to_s - from_s; }
  [[nodiscard]] bool overlaps(const Window& o) const { return from_s < o.to_s && o.from_s < to_s; }
};

/// Windows of each length sliding by half its length from the start; one more ending at the end when the last
/// one stops more than a quarter length short of it; the whole recording when it is shorter than a length, and
/// its two halves when it is shorter than twice the shortest length.
std::vector<Window> make_windows(double t0, double t1, const std::vector<double>& lengths) {
  std::vector<Window> out;
  bool whole = false;
  for (const double len : lengths) {
    if (t1 - t0 < len - 1e-9) {
      whole = true;
      continue;
    }
    const double step = 0.5 * len;
    double last_end = t0;
    for (int k = 0;; ++k) {
      const double a = t0 + step * k;
      if (a + len > t1 + 1e-9) {
        break;
      }
      out.push_back({a, a + len});
      last_end = a + len;
    }
    if (t1 - last_end > 0.25 * len) {
      out.push_back({t1 - len, t1});
    }
  }
  if (whole) {
    out.push_back({t0, t1});
  }
  // Too short for two windows of the shortest length without a shared sample: its halves too, so that
  // repeatability has one independent pair.
  if (!lengths.empty() && t1 - t0 < 2.0 * *std::min_element(lengths.begin(), lengths.end())) {
    const double mid = 0.5 * (t0 + t1);
    out.push_back({t0, mid});
    out.push_back({mid, t1});
  }
  return out;
}

io::Recording slice(const io::Recording& rec, const Window& w) {
  io::Recording out;
  out.has_imu = rec.has_imu;
  out.has_mag = rec.has_mag;
  out.has_quat = rec.has_quat;
  out.comments = rec.comments;
  for (std::size_t i = 0; i < rec.size(); ++i) {
    if (rec.t_s[i] >= w.from_s - 1e-9 && rec.t_s[i] < w.to_s - 1e-9) {
      out.t_s.push_back(rec.t_s[i]);
      out.rows.push_back(rec.rows[i]);
    }
  }
  return out;
}

/// The orientation sources a window is calibrated with.
///   none:     no orientation (Seel only; the magnetometer left out too, so nothing is fused)
///   sensor:   the sensors' own orientation (x-io: the NGIMU's on-board 9D; qmt: the file's quat turned into the
///             sensor frame by the constant rotation the reader estimates from the gyro)
///   file:     qmt: the file's quat as it is (a segment frame's orientation)
///   fusion9d: x-io: legcal's own 9D fusion from the magnetometer (the quaternions left out)
///   heading:  sensor, with each joint's relative heading turned by the best one of the 1-D search in this window
io::Recording variant(const io::Recording& base, const std::string& v) {
  io::Recording r = base;
  if (v == "none") {
    r.has_quat = {};
    r.has_mag = {};
  } else if (v == "fusion9d") {
    r.has_quat = {};
  }
  return r;
}

Eigen::Quaterniond rz(double psi_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(psi_rad, Eigen::Vector3d::UnitZ()));
}

/// B turned by psi_hip about the global vertical, C by psi_hip + psi_knee (psi_knee was found against the
/// original B, so C keeps that relative heading to the turned B).
io::Recording with_headings(const io::Recording& rec, double psi_hip_rad, double psi_knee_rad) {
  io::Recording r = rec;
  const Eigen::Quaterniond qb = rz(psi_hip_rad);
  const Eigen::Quaterniond qc = rz(psi_hip_rad + psi_knee_rad);
  for (auto& row : r.rows) {
    for (std::size_t s = 1; s < 3; ++s) {
      auto& q = row[s].quat_wxyz;
      const Eigen::Quaterniond p = ((s == 1 ? qb : qc) * Eigen::Quaterniond(q[0], q[1], q[2], q[3])).normalized();
      q = {p.w(), p.x(), p.y(), p.z()};
    }
  }
  return r;
}

json vec_json(const Vec3<double>& v) {
  json j = json::array();
  for (int i = 0; i < 3; ++i) {
    if (std::isfinite(v(i))) {
      j.push_back(v(i));
    } else {
      j.push_back(nullptr);
    }
  }
  return j;
}

/// |g^T Sigma g| over the parameters l_mB (3..5) and l_nB (6..8) for the gradient [u; -u] of |P (l_mB - l_nB)|.
double thigh_std(const MatN<double, 12>& cov, const Eigen::Vector3d& grad) {
  Eigen::Matrix<double, 12, 1> g = Eigen::Matrix<double, 12, 1>::Zero();
  g.segment<3>(3) = grad;
  g.segment<3>(6) = -grad;
  const double v = g.dot(cov * g);
  return v >= 0.0 && std::isfinite(v) ? std::sqrt(v) : std::numeric_limits<double>::quiet_NaN();
}

json motion_json(const io::Recording& rec) {
  json j;
  for (std::size_t s = 0; s < 3; ++s) {
    double sum = 0.0;
    for (const auto& row : rec.rows) {
      const auto& g = row[s].gyr_rad_s;
      sum += g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
    }
    j[std::string(1, io::kImuLetters[s])] = rec.size() > 0 ? std::sqrt(sum / static_cast<double>(rec.size())) : 0.0;
  }
  return j;
}

json nan_to_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

/// One calibration of one window: the estimate and everything the checks need.
json calibrate_window(const io::Recording& rec, const std::string& method, double sg_window_s) {
  host::PipelineOptions<double> opt;
  opt.calib.method = method_from_name(method);
  if (sg_window_s > 0.0) {
    opt.preprocess.sg_window_s = sg_window_s;
    opt.adapt.choose_window = false;  // the sweep's window as given
  }
  const auto res = host::run_pipeline<double>(rec, opt);
  if (!res) {
    // Every key the checks read, null: an input error has no estimate.
    const json none = json::array({nullptr, nullptr, nullptr});
    return {{"status", "error: " + res.error()},
            {"l_mA", none},
            {"l_mB", none},
            {"l_nB", none},
            {"l_nC", none},
            {"std", {{"l_mA", none}, {"l_mB", none}, {"l_nB", none}, {"l_nC", none}}},
            {"excitation", {{"hip", nullptr}, {"knee", nullptr}}},
            {"knee", {{"model", nullptr}, {"hinge_fraction", nullptr}, {"convention", nullptr}}},
            {"thigh_m", nullptr},
            {"thigh_std_m", nullptr},
            {"thigh_perp_m", nullptr},
            {"thigh_perp_std_m", nullptr},
            {"thigh_plausible", false},
            {"gate_ok", false}};
  }
  json j;
  j["sg_window_chosen_s"] = res->preprocess.sg_window_s;
  j["preprocessing"] = host::preprocessing_json(res->preprocessing, opt.adapt);
  const calib::CalibResult<double>& r = res->result;
  j["status"] = calib::to_string(r.status);
  j["solver_status"] = solver::to_string(r.solver_status);
  j["orientation_source"] = res->orientation_source;
  j["l_mA"] = vec_json(r.lever.l_ma_m);
  j["l_mB"] = vec_json(r.lever.l_mb_m);
  j["l_nB"] = vec_json(r.lever.l_nb_m);
  j["l_nC"] = vec_json(r.lever.l_nc_m);
  j["std"] = {{"l_mA", vec_json(r.std_m.l_ma_m)},
              {"l_mB", vec_json(r.std_m.l_mb_m)},
              {"l_nB", vec_json(r.std_m.l_nb_m)},
              {"l_nC", vec_json(r.std_m.l_nc_m)}};
  j["excitation"] = {{"hip", r.excitation_hip}, {"knee", r.excitation_knee}};
  j["knee"] = {{"model", r.knee_is_hinge ? "hinge" : "spherical"},
               {"hinge_fraction", r.knee_hinge_fraction},
               {"convention", r.hinge_convention_applied ? "closest_point" : "none"}};
  j["knee"]["along_axis"] = calib::to_string(r.knee_along_axis);
  j["knee"]["along_axis_data_weight"] = r.knee_along_axis_weight;
  j["knee"]["along_axis_sigma_m"] = nan_to_null(std::isfinite(r.knee_along_axis_sigma_m)
                                                    ? r.knee_along_axis_sigma_m
                                                    : std::numeric_limits<double>::quiet_NaN());
  // The pipeline's relative heading per joint (calib/heading.hpp): the correction of A's and C's heading onto B's.
  const auto heading_json = [](const calib::JointHeading<double>& h) {
    return json{{"estimated", h.estimated},
                {"applied", h.applied},
                {"psi_deg", h.psi_rad * 180.0 / M_PI},
                {"sigma_deg", h.sigma_rad * 180.0 / M_PI},
                {"determined", h.determined}};
  };
  j["heading"] = {{"hip", heading_json(r.heading.hip)}, {"knee", heading_json(r.heading.knee)}};
  j["orientation_gyro_mismatch"] = {r.orientation_check.mismatch[0], r.orientation_check.mismatch[1],
                                    r.orientation_check.mismatch[2]};
  j["knee_axis_B"] = vec_json(r.knee_axis_b);
  j["residual_rms"] = r.residual_rms;
  // The gate's verdicts (calib/gate.hpp): "ok" below means the calibration's status and the gate on both joints.
  j["gate_ok"] = r.ok() && res->gate.ok();
  j["verdict"] = {{"hip", calib::to_string(res->gate.hip.verdict)},
                  {"hip_reason", calib::to_string(res->gate.hip.reason)},
                  {"knee", calib::to_string(res->gate.knee.verdict)},
                  {"knee_reason", calib::to_string(res->gate.knee.reason)}};
  const Eigen::Vector3d d = r.lever.l_mb_m - r.lever.l_nb_m;
  const double thigh = d.norm();
  const Eigen::Vector3d k = r.knee_axis_b.norm() > 0.5 ? r.knee_axis_b.normalized() : Eigen::Vector3d::Zero();
  const Eigen::Vector3d dp = d - d.dot(k) * k;
  const auto& cov = r.observability.covariance;
  j["thigh_m"] = nan_to_null(thigh);
  j["thigh_std_m"] = nan_to_null(thigh > 0.0 ? thigh_std(cov, d / thigh) : std::numeric_limits<double>::quiet_NaN());
  j["thigh_perp_m"] = nan_to_null(dp.norm());
  j["thigh_perp_std_m"] =
      nan_to_null(dp.norm() > 0.0 ? thigh_std(cov, dp / dp.norm()) : std::numeric_limits<double>::quiet_NaN());
  j["thigh_plausible"] = thigh >= kThighMin_m && thigh <= kThighMax_m;
  return j;
}

/// Preprocessed frames of a window (the pipeline's default preprocessing), for the heading and timing analysis.
std::vector<KinFrame<double>> preprocessed(const io::Recording& rec, double sg_window_s, double* rate_hz,
                                           std::string* error) {
  auto w = host::to_frames<double>(rec);
  if (!w) {
    *error = w.error();
    return {};
  }
  std::vector<KinFrame<double>> pre(calib::preprocess_max_output(w->frames.size()));
  calib::PreprocessOptions<double> po;
  if (sg_window_s > 0.0) {
    po.sg_window_s = sg_window_s;
  }
  const auto n = calib::preprocess<double>(Span<const KinFrame<double>>(w->frames.data(), w->frames.size()), w->rate_hz,
                                           po, Span<KinFrame<double>>(pre));
  if (!n) {
    *error = calib::to_string(n.error());
    return {};
  }
  pre.resize(*n);
  *rate_hz = w->rate_hz;
  return pre;
}

json heading_json(const real::HeadingSearch& h) {
  return {{"psi_deg", h.psi_deg},
          {"rms0_mps2", h.rms0},
          {"rms_best_mps2", h.rms_best},
          {"rms_drop", h.rms0 > 0.0 ? 1.0 - h.rms_best / h.rms0 : 0.0},
          {"second_minimum_cost_ratio", h.second_ratio}};
}

/// The 1-D relative-heading search of both joints over a window, and over its two halves (drift).
json analyse_heading(const io::Recording& rec, double sg_window_s) {
  json j;
  double rate = 0.0;
  std::string err;
  const auto frames = preprocessed(rec, sg_window_s, &rate, &err);
  if (frames.empty()) {
    j["error"] = err;
    return j;
  }
  const std::size_t n = frames.size();
  for (const auto& [name, joint] :
       {std::pair{"hip", real::JointPair::kHip}, std::pair{"knee", real::JointPair::kKnee}}) {
    const auto whole = real::search_heading(real::accumulate_heading_form(frames, joint, 0, n));
    const auto first = real::search_heading(real::accumulate_heading_form(frames, joint, 0, n / 2));
    const auto second = real::search_heading(real::accumulate_heading_form(frames, joint, n / 2, n));
    json h = heading_json(whole);
    const double half_s = 0.5 * static_cast<double>(n) / rate;
    double dpsi = second.psi_deg - first.psi_deg;
    dpsi -= 360.0 * std::round(dpsi / 360.0);
    h["first_half_psi_deg"] = first.psi_deg;
    h["second_half_psi_deg"] = second.psi_deg;
    h["drift_deg_per_s"] = dpsi / half_s;
    j[name] = h;
  }
  return j;
}

/// Shifts of B against A (hip) and of C against B (knee), -60..60 ms, with the relative heading refound at each
/// shift: where the residual of (13) is least.
json analyse_timing(const io::Recording& rec, double sg_window_s) {
  json j;
  double rate = 0.0;
  std::string err;
  const auto frames = preprocessed(rec, sg_window_s, &rate, &err);
  if (frames.empty()) {
    j["error"] = err;
    return j;
  }
  constexpr double kMaxShift_s = 0.06;
  const auto margin = static_cast<std::size_t>(std::ceil(kMaxShift_s * rate)) + 2;
  for (const auto& [name, joint, imu] : {std::tuple{"hip", real::JointPair::kHip, std::size_t{1}},
                                         std::tuple{"knee", real::JointPair::kKnee, std::size_t{2}}}) {
    json scan = json::array();
    double best_tau = 0.0;
    double best_rms = std::numeric_limits<double>::infinity();
    double rms_zero = 0.0;
    for (int k = -12; k <= 12; ++k) {
      const double tau = 0.005 * k;
      const auto shifted = real::shift_imu(frames, imu, tau, rate, margin);
      const auto h = real::search_heading(real::accumulate_heading_form(shifted, joint, 0, shifted.size()));
      scan.push_back({{"shift_ms", 1e3 * tau}, {"rms_mps2", h.rms_best}, {"psi_deg", h.psi_deg}});
      if (k == 0) {
        rms_zero = h.rms_best;
      }
      if (h.rms_best < best_rms) {
        best_rms = h.rms_best;
        best_tau = tau;
      }
    }
    j[name] = {{"shifted_imu", std::string(1, io::kImuLetters[imu])},
               {"best_shift_ms", 1e3 * best_tau},
               {"rms_at_best_mps2", best_rms},
               {"rms_at_zero_mps2", rms_zero},
               {"scan", scan}};
  }
  return j;
}

json agreement_json(const datasets::GyroAgreement& a) {
  return {{"samples", a.samples},
          {"gyro_rms_rad_s", a.gyro_rms_rad_s},
          {"rate_error_rms_rad_s", a.rate_error_rms_rad_s},
          {"angle_error_rms_deg_100ms", a.angle_error_rms_deg_100ms},
          {"angle_error_rms_deg_1s", a.angle_error_rms_deg_1s}};
}

json gravity_json(const datasets::GravityAtRest& g) {
  return {{"samples", g.samples}, {"mean_global_mps2", g.mean_global}, {"tilt_from_up_deg", g.tilt_from_up_deg}};
}

// ---------------------------------------------------------------------------------------------------------------
// The recordings

struct LegSource {
  std::string leg;
  io::Recording rec;       ///< with the sensors' orientation (variant "sensor"), and mag where the recording has it
  io::Recording file_rec;  ///< qmt: with the file's quat as stored (variant "file"); empty otherwise
};

struct RecordingPlan {
  std::string name;
  std::vector<LegSource> legs;
  std::vector<Window> windows;
  std::vector<std::string> orientation_variants;  ///< for the orientation-based methods; seel always runs on none
  json checks;                                    ///< orientation against the gyros, per IMU
};

Expected<RecordingPlan, std::string> plan_qmt(const std::string& dir, const RealOptions& o) {
  const std::string path = dir + "/" + datasets::kQmtFileName;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return make_unexpected(path + " not found");
  }
  const auto data = datasets::read_qmt_full_body(path);
  if (!data) {
    return make_unexpected(data.error());
  }
  RecordingPlan p;
  p.name = kQmt;
  p.orientation_variants = {"sensor", "file", "heading"};
  for (const datasets::Leg leg : {datasets::Leg::kLeft, datasets::Leg::kRight}) {
    datasets::QmtLegOptions lo;
    lo.leg = leg;
    auto rec = datasets::qmt_leg_recording(*data, lo);
    lo.orientation = datasets::QmtOrientation::kFile;
    auto file_rec = datasets::qmt_leg_recording(*data, lo);
    if (!rec || !file_rec) {
      return make_unexpected(rec ? file_rec.error() : rec.error());
    }
    p.legs.push_back({datasets::to_string(leg), std::move(*rec), std::move(*file_rec)});
  }
  p.windows = make_windows(data->t_s.front(), data->t_s.back() + 1.0 / data->rate_hz, o.window_lengths_s);
  json checks = json::array();
  for (const auto& c : datasets::check_qmt_orientations(*data)) {
    checks.push_back({{"imu", c.segment},
                      {"frame_rotation_deg", c.frame_rotation_deg},
                      {"q_qs_wxyz", c.q_qs_wxyz},
                      {"file", agreement_json(c.file)},
                      {"sensor", agreement_json(c.sensor)},
                      {"gravity_at_rest_file", gravity_json(c.gravity_file)},
                      {"gravity_at_rest_sensor", gravity_json(c.gravity_sensor)}});
  }
  p.checks = checks;
  return p;
}

Expected<RecordingPlan, std::string> plan_xio(const std::string& dir, const RealOptions& o) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return make_unexpected(dir + " not found");
  }
  RecordingPlan p;
  p.name = kXio;
  p.orientation_variants = {"sensor", "fusion9d", "heading"};
  json checks = json::array();
  for (const char* side : {"left", "right"}) {
    io::XioImportOptions xo;
    xo.side = side;
    io::XioImportStats st;
    auto rec = io::import_xio(dir, xo, &st);
    if (!rec) {
      return make_unexpected(rec.error());
    }
    if (!(rec->has_quat[0] && rec->has_quat[1] && rec->has_quat[2])) {
      return make_unexpected(dir + ": no Quaternion.csv for every sensor of the " + side + " leg");
    }
    // The sensors' own orientation against their gyro, at the sensors' own rate and timestamps.
    for (std::size_t s = 0; s < 3; ++s) {
      if (std::string(side) == "right" && s == 0) {
        continue;  // the pelvis once
      }
      const std::string folder = dir + "/" + st.folders[s] + "/";
      std::ifstream fi(folder + "Inertial.csv");
      std::ifstream fq(folder + "Quaternion.csv");
      const auto in = io::parse_xio_csv(fi, io::XioFile::kInertial, folder + "Inertial.csv");
      const auto qs = io::parse_xio_csv(fq, io::XioFile::kQuaternion, folder + "Quaternion.csv");
      if (!in || !qs || in->size() != qs->size()) {
        continue;
      }
      std::vector<std::array<double, 3>> gyr(in->size());
      std::vector<std::array<double, 3>> acc(in->size());
      std::vector<std::array<double, 4>> q(qs->size());
      for (std::size_t i = 0; i < in->size(); ++i) {
        gyr[i] = {in->values[6 * i], in->values[6 * i + 1], in->values[6 * i + 2]};
        acc[i] = {in->values[6 * i + 3], in->values[6 * i + 4], in->values[6 * i + 5]};
        q[i] = {qs->values[4 * i], qs->values[4 * i + 1], qs->values[4 * i + 2], qs->values[4 * i + 3]};
      }
      const double dt = (in->t_s.back() - in->t_s.front()) / static_cast<double>(in->size() - 1);
      checks.push_back({{"imu", st.folders[s]},
                        {"sensor", agreement_json(datasets::gyro_agreement(q, gyr, dt))},
                        {"gravity_at_rest_sensor", gravity_json(datasets::gravity_at_rest(q, acc, gyr))}});
    }
    p.legs.push_back({side, std::move(*rec), {}});
  }
  p.checks = checks;
  // Both legs' grids start at 0; the windows cover the shorter one.
  double end_s = 1e300;
  for (const LegSource& l : p.legs) {
    end_s = std::min(end_s, l.rec.t_s.back() + (l.rec.t_s[1] - l.rec.t_s[0]));
  }
  p.windows = make_windows(0.0, end_s, o.window_lengths_s);
  return p;
}

// ---------------------------------------------------------------------------------------------------------------
// Summaries

std::vector<double> numbers(const std::vector<const json*>& rows, const char* key) {
  std::vector<double> v;
  for (const json* r : rows) {
    if (r->contains(key) && (*r)[key].is_number()) {
      v.push_back((*r)[key].get<double>());
    }
  }
  return v;
}

double median(std::vector<double> v) {
  if (v.empty()) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

/// Repeatability over pairs of windows that share no sample: |difference| against the combined stated 1-sigma.
json repeatability(const std::vector<const json*>& rows) {
  std::size_t pairs = 0;
  std::size_t within = 0;
  std::vector<double> z;
  std::size_t comp_pairs = 0;
  std::size_t comp_within = 0;
  std::vector<double> comp_z;
  for (std::size_t a = 0; a < rows.size(); ++a) {
    for (std::size_t b = a + 1; b < rows.size(); ++b) {
      const json& ra = *rows[a];
      const json& rb = *rows[b];
      const Window wa{ra["window"]["from_s"].get<double>(), ra["window"]["to_s"].get<double>()};
      const Window wb{rb["window"]["from_s"].get<double>(), rb["window"]["to_s"].get<double>()};
      if (wa.overlaps(wb)) {
        continue;
      }
      if (ra["thigh_m"].is_number() && rb["thigh_m"].is_number() && ra["thigh_std_m"].is_number() &&
          rb["thigh_std_m"].is_number()) {
        const double s = std::hypot(ra["thigh_std_m"].get<double>(), rb["thigh_std_m"].get<double>());
        const double d = std::abs(ra["thigh_m"].get<double>() - rb["thigh_m"].get<double>());
        if (s > 0.0) {
          z.push_back(d / s);
          ++pairs;
          within += d <= 2.0 * s ? 1U : 0U;
        }
      }
      for (const char* key : {"l_mA", "l_mB", "l_nB", "l_nC"}) {
        for (std::size_t i = 0; i < 3; ++i) {
          const json& va = ra[key][i];
          const json& vb = rb[key][i];
          const json& sa = ra["std"][key][i];
          const json& sb = rb["std"][key][i];
          if (va.is_number() && vb.is_number() && sa.is_number() && sb.is_number()) {
            const double s = std::hypot(sa.get<double>(), sb.get<double>());
            const double d = std::abs(va.get<double>() - vb.get<double>());
            if (s > 0.0) {
              comp_z.push_back(d / s);
              ++comp_pairs;
              comp_within += d <= 2.0 * s ? 1U : 0U;
            }
          }
        }
      }
    }
  }
  return {{"thigh_pairs", pairs},
          {"thigh_within_2sigma", pairs > 0 ? json(static_cast<double>(within) / static_cast<double>(pairs)) : json()},
          {"thigh_median_z", nan_to_null(median(z))},
          {"component_pairs", comp_pairs},
          {"components_within_2sigma",
           comp_pairs > 0 ? json(static_cast<double>(comp_within) / static_cast<double>(comp_pairs)) : json()},
          {"component_median_z", nan_to_null(median(comp_z))}};
}

json leg_summary(const std::vector<const json*>& rows) {
  std::vector<const json*> ok;
  std::size_t ok_implausible = 0;
  for (const json* r : rows) {
    if ((*r)["status"] == "ok" && r->value("gate_ok", false)) {
      ok.push_back(r);
      ok_implausible += (*r)["thigh_plausible"].get<bool>() ? 0U : 1U;
    }
  }
  const auto all_thigh = numbers(rows, "thigh_m");
  const auto ok_thigh = numbers(ok, "thigh_m");
  auto range = [](const std::vector<double>& v) {
    if (v.empty()) {
      return json();
    }
    return json::array({*std::min_element(v.begin(), v.end()), *std::max_element(v.begin(), v.end())});
  };
  std::map<std::string, int> statuses;
  for (const json* r : rows) {
    statuses[(*r)["status"].get<std::string>().substr(0, 5) == "error" ? "error" : (*r)["status"].get<std::string>()]++;
  }
  json st = json::object();
  for (const auto& [k, v] : statuses) {
    st[k] = v;
  }
  return {{"windows", rows.size()},
          {"ok", ok.size()},
          {"statuses", st},
          {"ok_implausible_thigh", ok_implausible},
          {"thigh_median_all_m", nan_to_null(median(all_thigh))},
          {"thigh_range_all_m", range(all_thigh)},
          {"thigh_median_ok_m", nan_to_null(median(ok_thigh))},
          {"thigh_range_ok_m", range(ok_thigh)},
          {"thigh_std_median_ok_m", nan_to_null(median(numbers(ok, "thigh_std_m")))},
          {"repeatability_ok", repeatability(ok)},
          {"repeatability_all", repeatability(rows)}};
}

json summarise(const json& windows) {
  // group by (orientation source, method, smoothing), then leg
  using Key = std::tuple<std::string, std::string, double>;
  std::map<Key, std::map<std::string, std::vector<const json*>>> groups;
  std::vector<Key> order;
  for (const json& w : windows) {
    const double sg = w.contains("sg_window_s") ? w["sg_window_s"].get<double>() : 0.0;
    const Key key{w["orientation"].get<std::string>(), w["method"].get<std::string>(), sg};
    if (groups.find(key) == groups.end()) {
      order.push_back(key);
    }
    groups[key][w["leg"].get<std::string>()].push_back(&w);
  }
  json out = json::array();
  for (const auto& key : order) {
    json s = {{"orientation", std::get<0>(key)},
              {"method", std::get<1>(key)},
              {"sg_window_s", std::get<2>(key)},
              {"sg_default", groups[key].begin()->second.front()->value("sg_default", true)}};
    auto& legs = groups[key];
    for (const char* leg : {"left", "right"}) {
      s[leg] = leg_summary(legs[leg]);
    }
    // Copies: adding keys to an ordered_json moves its members.
    const json l = s["left"];
    const json r = s["right"];
    s["left_minus_right_ok_m"] = l["thigh_median_ok_m"].is_number() && r["thigh_median_ok_m"].is_number()
                                     ? json(l["thigh_median_ok_m"].get<double>() - r["thigh_median_ok_m"].get<double>())
                                     : json();
    s["left_minus_right_all_m"] =
        l["thigh_median_all_m"].is_number() && r["thigh_median_all_m"].is_number()
            ? json(l["thigh_median_all_m"].get<double>() - r["thigh_median_all_m"].get<double>())
            : json();
    // Same span, both legs: the difference window by window.
    std::vector<double> diffs;
    for (const json* a : legs["left"]) {
      for (const json* b : legs["right"]) {
        if ((*a)["window"] == (*b)["window"] && (*a)["thigh_m"].is_number() && (*b)["thigh_m"].is_number()) {
          diffs.push_back((*a)["thigh_m"].get<double>() - (*b)["thigh_m"].get<double>());
        }
      }
    }
    s["left_minus_right_same_window_median_m"] = nan_to_null(median(diffs));
    out.push_back(s);
  }
  return out;
}

/// Pass/fail of the targets, for the default method on the main orientation source.
json targets(const json& summary, const std::string& recording) {
  json out = json::array();
  for (const json& s : summary) {
    if ((s["orientation"] != "sensor" && s["orientation"] != "none") || !s["sg_default"].get<bool>()) {
      continue;
    }
    const std::string m = s["method"].get<std::string>();
    auto add = [&](const std::string& what, const json& measured, const std::string& required, bool pass) {
      out.push_back({{"recording", recording},
                     {"method", m},
                     {"what", what},
                     {"measured", measured},
                     {"required", required},
                     {"pass", pass}});
    };
    for (const char* leg : {"left", "right"}) {
      const json& l = s[leg];
      const json med = l["thigh_median_ok_m"];
      add(std::string(leg) + " thigh, median of ok windows (m)", med, "0.33-0.50",
          med.is_number() && med.get<double>() >= kThighMin_m && med.get<double>() <= kThighMax_m);
      add(std::string(leg) + " ok windows with an implausible thigh", l["ok_implausible_thigh"], "0",
          l["ok_implausible_thigh"].get<int>() == 0);
      const json rep = l["repeatability_ok"]["thigh_within_2sigma"];
      add(std::string(leg) + " ok window pairs (no shared sample) whose thighs agree within 2 sigma", rep, ">= 0.95",
          rep.is_number() && rep.get<double>() >= 0.95);
    }
    const json lr = s["left_minus_right_ok_m"];
    add("left - right thigh, medians of ok windows (m)", lr, "|.| <= 0.015",
        lr.is_number() && std::abs(lr.get<double>()) <= 0.015);
  }
  return out;
}

}  // namespace

std::string default_real_data_dir() {
  if (const char* env = std::getenv("LEGCAL_DATA"); env != nullptr && *env != '\0') {
    return env;
  }
  return std::string(LEGCAL_SOURCE_DIR) + "/../shared/data";
}

json run_real(const RealOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  json out;
  out["meta"] = {{"data_dir", o.data_dir},
                 {"window_lengths_s", o.window_lengths_s},
                 {"window_rule",
                  "each length slides by half its length from the start; one more ends at the end "
                  "when the last stops over a quarter length short; the whole recording when shorter "
                  "than a length"},
                 {"methods", o.methods},
                 {"thigh", "hip-to-knee distance |l_mB - l_nB|; thigh_perp: its part perpendicular to the knee axis"},
                 {"plausible_thigh_m", {kThighMin_m, kThighMax_m}}};
  std::error_code ec;
  const bool have_dir = std::filesystem::is_directory(o.data_dir, ec);
  std::vector<RecordingPlan> plans;
  json recordings = json::object();
  for (const char* name : {kQmt, kXio}) {
    if (!have_dir) {
      recordings[name] = {{"skipped", "data folder " + o.data_dir + " not found"}};
      continue;
    }
    auto plan = std::string(name) == kQmt ? plan_qmt(o.data_dir + "/" + kQmt, o) : plan_xio(o.data_dir + "/" + kXio, o);
    if (!plan) {
      recordings[name] = {{"skipped", plan.error()}};
      continue;
    }
    plans.push_back(std::move(*plan));
  }

  // Phase 1: the heading search (it decides the "heading" variant) and the timing scan, per leg and window.
  struct AnalysisJob {
    std::size_t plan, leg, window;
  };
  std::vector<AnalysisJob> analysis;
  for (std::size_t p = 0; p < plans.size(); ++p) {
    for (std::size_t l = 0; l < plans[p].legs.size(); ++l) {
      for (std::size_t w = 0; w < plans[p].windows.size(); ++w) {
        analysis.push_back({p, l, w});
      }
    }
  }
  // Phase 2: calibrations.
  struct CalJob {
    std::size_t plan, leg, window;
    std::string variant, method;
    double sg_window_s;        ///< 0: the pipeline's default
    std::size_t analysis = 0;  ///< heading variant: which analysis preprocessing found the headings
  };
  std::vector<CalJob> cals;
  const std::vector<double> asgs = o.analysis_sg_windows_s.empty() ? std::vector<double>{0.0} : o.analysis_sg_windows_s;
  const std::vector<double> sgs = o.sg_windows_s.empty() ? std::vector<double>{0.0} : o.sg_windows_s;
  for (std::size_t p = 0; p < plans.size(); ++p) {
    for (std::size_t l = 0; l < plans[p].legs.size(); ++l) {
      for (std::size_t w = 0; w < plans[p].windows.size(); ++w) {
        for (const std::string& m : o.methods) {
          const bool oriented = calib::needs_orientation(method_from_name(m));
          // The main source (sensor; none for Seel) with every smoothing, the others with the default one.
          for (const double sg : sgs) {
            cals.push_back({p, l, w, oriented ? "sensor" : "none", m, sg});
          }
          if (!oriented) {
            continue;
          }
          for (const std::string& v : plans[p].orientation_variants) {
            if (v == "heading") {
              // With the headings the search found on the same preprocessing.
              for (std::size_t k = 0; k < asgs.size(); ++k) {
                cals.push_back({p, l, w, v, m, asgs[k], k});
              }
            } else if (v != "sensor") {
              cals.push_back({p, l, w, v, m, 0.0});
            }
          }
        }
      }
    }
  }
  const std::size_t total = analysis.size() + cals.size();
  std::atomic<std::size_t> done{0};
  const unsigned threads = std::max(1U, std::min(o.threads > 0 ? o.threads : std::thread::hardware_concurrency(), 2U));
  auto run_pool = [&](std::size_t count, const std::function<void(std::size_t)>& job) {
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) {
      pool.emplace_back([&]() {
        for (std::size_t i = next++; i < count; i = next++) {
          job(i);
          const std::size_t d = ++done;
          if (o.progress) {
            o.progress(d, total, "real recordings");
          }
        }
      });
    }
    for (std::thread& t : pool) {
      t.join();
    }
  };
  auto window_slice = [&](std::size_t p, std::size_t l, std::size_t w) {
    return slice(plans[p].legs[l].rec, plans[p].windows[w]);
  };
  std::vector<json> headings(analysis.size());
  run_pool(analysis.size(), [&](std::size_t i) {
    const AnalysisJob& a = analysis[i];
    const io::Recording rec = window_slice(a.plan, a.leg, a.window);
    json j = {{"leg", plans[a.plan].legs[a.leg].leg},
              {"window",
               {{"from_s", plans[a.plan].windows[a.window].from_s}, {"to_s", plans[a.plan].windows[a.window].to_s}}}};
    json by = json::array();
    for (const double sg : asgs) {
      by.push_back({{"sg_window_s", sg > 0.0 ? sg : calib::PreprocessOptions<double>().sg_window_s},
                    {"sg_default", sg <= 0.0},
                    {"heading", analyse_heading(rec, sg)},
                    {"timing", analyse_timing(rec, sg)}});
    }
    j["by_preprocessing"] = by;
    headings[i] = j;
  });
  auto heading_of = [&](std::size_t p, std::size_t l, std::size_t w, std::size_t k, const char* joint) {
    for (std::size_t i = 0; i < analysis.size(); ++i) {
      if (analysis[i].plan == p && analysis[i].leg == l && analysis[i].window == w) {
        const json& h = headings[i]["by_preprocessing"][k]["heading"];
        return h.contains(joint) ? h[joint]["psi_deg"].get<double>() * kPi / 180.0 : 0.0;
      }
    }
    return 0.0;
  };
  std::vector<json> results(cals.size());
  run_pool(cals.size(), [&](std::size_t i) {
    const CalJob& c = cals[i];
    const io::Recording base = window_slice(c.plan, c.leg, c.window);
    io::Recording rec;
    if (c.variant == "heading") {
      rec = with_headings(base, heading_of(c.plan, c.leg, c.window, c.analysis, "hip"),
                          heading_of(c.plan, c.leg, c.window, c.analysis, "knee"));
    } else if (c.variant == "file") {
      rec = slice(plans[c.plan].legs[c.leg].file_rec, plans[c.plan].windows[c.window]);
    } else {
      rec = variant(base, c.variant);
    }
    const Window& w = plans[c.plan].windows[c.window];
    json j = {{"leg", plans[c.plan].legs[c.leg].leg},
              {"orientation", c.variant},
              {"method", c.method},
              {"sg_default", c.sg_window_s <= 0.0},
              {"sg_window_s", c.sg_window_s > 0.0 ? c.sg_window_s : calib::PreprocessOptions<double>().sg_window_s},
              {"window", {{"from_s", w.from_s}, {"to_s", w.to_s}, {"length_s", w.length_s()}}},
              {"motion_rms_rad_s", motion_json(base)}};
    j.update(calibrate_window(rec, c.method, c.sg_window_s));
    results[i] = j;
  });

  for (std::size_t p = 0; p < plans.size(); ++p) {
    json r;
    r["orientation_checks"] = plans[p].checks;
    r["orientation_variants"] = plans[p].orientation_variants;
    json windows = json::array();
    for (std::size_t i = 0; i < cals.size(); ++i) {
      if (cals[i].plan == p) {
        windows.push_back(results[i]);
      }
    }
    json ana = json::array();
    for (std::size_t i = 0; i < analysis.size(); ++i) {
      if (analysis[i].plan == p) {
        ana.push_back(headings[i]);
      }
    }
    r["summary"] = summarise(windows);
    r["targets"] = targets(r["summary"], plans[p].name);
    r["heading_and_timing"] = ana;
    r["windows"] = windows;
    recordings[plans[p].name] = r;
  }
  out["recordings"] = recordings;
  out["meta"]["elapsed_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace legcal::eval
