// The realistic condition: windows simulated with the real-body artefacts, calibrated by each estimator through the
// product's own pipeline, scored against the truth; jobs on a small thread pool, each into its own slot.
#include "legcal/eval/realistic.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "legcal/eval/eval.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/sim/body/rng.hpp"
#include "legcal/sim/simulator.hpp"
#include "pool.hpp"
#include "trust_report.hpp"

namespace legcal::eval {
namespace {

using Json = nlohmann::ordered_json;
using Vec3d = Eigen::Vector3d;

Json finite_or_null(double x) {
  return std::isfinite(x) ? Json(x) : Json(nullptr);
}

Json array12(const std::array<double, 12>& a) {
  Json j = Json::array();
  for (const double x : a) {
    j.push_back(finite_or_null(x));
  }
  return j;
}

std::array<double, 12> stacked(const LeverArms<double>& l) {
  std::array<double, 12> out{};
  const Vec3<double>* v[4] = {&l.l_ma_m, &l.l_mb_m, &l.l_nb_m, &l.l_nc_m};
  for (std::size_t k = 0; k < 4; ++k) {
    for (int i = 0; i < 3; ++i) {
      out[3 * k + static_cast<std::size_t>(i)] = (*v[k])(i);
    }
  }
  return out;
}

std::array<std::array<double, 3>, 4> unstack(const std::array<double, 12>& x) {
  std::array<std::array<double, 3>, 4> out{};
  for (std::size_t k = 0; k < 4; ++k) {
    out[k] = {x[3 * k], x[3 * k + 1], x[3 * k + 2]};
  }
  return out;
}

Json errors_json(const Errors& e) {
  return {{"rmse_m", e.rmse_m},
          {"rmse_3d_m", e.rmse_3d_m},
          {"hip_rmse_m", e.hip_rmse_m},
          {"knee_perp_rmse_m", e.knee_perp_rmse_m}};
}

Vec3d vec(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}

// The error the IMUs' mean pose on their segments over the window alone would cause: a calibration that finds the
// lever arms of each IMU's average position and orientation exactly still differs from the nominal truth by this
// much. A lever arm l = R_nominal^T d (d: from the joint centre, segment frame) becomes R_mean^T (d + mean shift).
Errors displacement_floor(const sim::Truth& t) {
  std::array<Eigen::Matrix3d, 3> nominal;
  std::array<Eigen::Matrix3d, 3> mean;
  std::array<Vec3d, 3> shift;
  for (std::size_t s = 0; s < 3; ++s) {
    const auto& q = t.mount_quat_wxyz[s];
    nominal[s] = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
    const Vec3d rv = vec(t.recording[s].mean_rotation_segment_rad);
    const Eigen::Matrix3d rot =
        rv.norm() > 0.0 ? Eigen::Matrix3d(Eigen::AngleAxisd(rv.norm(), rv.normalized())) : Eigen::Matrix3d::Identity();
    mean[s] = rot * nominal[s];
    shift[s] = vec(t.recording[s].mean_displacement_segment_m);
  }
  auto moved = [&](const std::array<double, 3>& l, std::size_t s) {
    const Vec3d d = nominal[s] * vec(l) + shift[s];  // joint centre to IMU, segment frame
    const Vec3d out = mean[s].transpose() * d;
    return std::array<double, 3>{out.x(), out.y(), out.z()};
  };
  const std::array<std::array<double, 3>, 4> est = {moved(t.l_mA, 0), moved(t.l_mB, 1), moved(t.l_nB, 1),
                                                    moved(t.l_nC, 2)};
  return errors_against_truth(est, t);
}

}  // namespace

RealisticEstimator pipeline_estimator(const std::string& method) {
  calib::Method m = calib::Method::kAuto;
  bool found = false;
  for (const calib::Method c : {calib::Method::kSeel, calib::Method::kSeelCorrected, calib::Method::kRelative,
                                calib::Method::kCoupled, calib::Method::kAuto}) {
    if (method == calib::to_string(c)) {
      m = c;
      found = true;
    }
  }
  if (!found) {
    throw std::invalid_argument("unknown method " + method);
  }
  return {method, [m](const io::Recording& rec) {
            host::PipelineOptions<double> po;
            po.calib.method = m;
            WindowEstimate e;
            const auto r = host::run_pipeline<double>(rec, po);
            if (!r) {
              e.status = "error: " + r.error();
              e.lever_m.fill(std::nan(""));
              e.sigma_m.fill(std::nan(""));
              return e;
            }
            const calib::CalibResult<double>& c = r->result;
            e.status = calib::to_string(c.status);
            e.lever_m = stacked(c.lever);
            e.sigma_m = stacked(c.std_m);
            e.excitation_hip = c.excitation_hip;
            e.excitation_knee = c.excitation_knee;
            e.iterations = c.iterations;
            const Json full = host::result_to_json(*r, po);
            for (const char* key : {"method", "solver_status", "knee", "axes_source", "window", "preprocessing",
                                    "uncertainty", "gate", "residual_rms"}) {
              if (full.contains(key)) {
                e.details[key] = full[key];
              }
            }
            return e;
          }};
}

std::vector<RealisticEstimator> realistic_estimators() {
  std::vector<RealisticEstimator> out;
  for (const char* m : {"seel", "relative", "coupled", "auto"}) {
    out.push_back(pipeline_estimator(m));
  }
  return out;
}

std::vector<RealisticMotion> realistic_motions() {
  using sim::Motion;
  return {{"walk-0.8", Motion::kWalk, 0.8},
          {"walk-1.2", Motion::kWalk, 1.2},
          {"walk-1.6", Motion::kWalk, 1.6},
          {"run", Motion::kRun, 3.0},
          {"sit-to-stand", Motion::kSitToStand},
          {"squat", Motion::kSquat},
          {"leg-swing", Motion::kLegSwing},
          {"mixed", Motion::kMixed},
          {"type1", Motion::kType1},
          {"type2", Motion::kType2}};
}

const char* to_string(Split s) noexcept {
  return s == Split::kTune ? "tune" : "report";
}

std::uint64_t realistic_seed(Split split, std::uint64_t base_seed, std::size_t motion_index, std::size_t k) {
  // Disjoint by construction: (motion, k, split) map to distinct indices (the split is the lowest bit), and
  // splitmix64 is a bijection of its 64-bit input, so for one base seed no tune seed equals a report seed.
  const std::uint64_t index =
      ((static_cast<std::uint64_t>(motion_index) << 32U) ^ (static_cast<std::uint64_t>(k) << 1U)) |
      (split == Split::kTune ? 0U : 1U);
  return sim::splitmix64(sim::splitmix64(base_seed ^ 0x7265616C69737469ULL) ^ index);
}

RealisticOptions quick_realistic(RealisticOptions o) {
  o.quick = true;
  o.windows_s = {10.0};
  o.sources = {sim::OrientationSource::k9d, sim::OrientationSource::k6d};
  std::vector<RealisticMotion> keep;
  for (const RealisticMotion& m : realistic_motions()) {
    if (m.name == "walk-1.2" || m.name == "squat" || m.name == "type1") {
      keep.push_back(m);
    }
  }
  o.motions = keep;
  o.bodies = 1;
  return o;
}

sim::SimConfig realistic_window_config(const RealisticMotion& m, double window_s, sim::OrientationSource source,
                                       std::uint64_t seed, double rate_hz) {
  sim::SimConfig c;
  c.motion = m.motion;
  c.motion_type = m.motion == sim::Motion::kType1 ? 1 : m.motion == sim::Motion::kType2 ? 2 : 0;
  if (m.speed_mps > 0.0) {
    c.speed_mps = m.speed_mps;
  }
  if (sim::is_paper_type(m.motion)) {
    c.axis_isolation = false;  // told to move, not to move one joint at a time
  }
  c.seed = seed;
  c.duration_s = window_s;
  c.rate_hz = rate_hz;
  sim::apply_realistic(&c);
  sim::apply_orientation_source(source, window_s, &c.noise);
  c.with_mag = source != sim::OrientationSource::k6d;  // a 6D system has no magnetometer
  return c;
}

nlohmann::ordered_json run_realistic(const RealisticOptions& opt, const std::vector<RealisticEstimator>& estimators) {
  if (opt.bodies < 1 || opt.windows_s.empty() || opt.sources.empty() || opt.motions.empty() || estimators.empty()) {
    throw std::invalid_argument("the realistic condition needs motions, windows, sources, bodies and estimators");
  }
  const auto t_start = std::chrono::steady_clock::now();
  const std::size_t n_m = opt.motions.size();
  const std::size_t n_w = opt.windows_s.size();
  const std::size_t n_s = opt.sources.size();
  const auto n_b = static_cast<std::size_t>(opt.bodies);
  const std::size_t total = n_m * n_w * n_s * n_b;
  std::vector<Json> windows(total);
  std::atomic<std::size_t> done{0};
  const std::vector<RealisticMotion> all = realistic_motions();
  detail::run_pool(total, std::max(1U, opt.threads), [&](std::size_t job) {
    const std::size_t mi = job / (n_w * n_s * n_b);
    const std::size_t wi = (job / (n_s * n_b)) % n_w;
    const std::size_t si = (job / n_b) % n_s;
    const std::size_t k = job % n_b;
    const RealisticMotion& m = opt.motions[mi];
    // The seed follows the motion's place in the full list, so a subset (--quick) uses the same bodies.
    std::size_t motion_index = mi;
    for (std::size_t a = 0; a < all.size(); ++a) {
      if (all[a].name == m.name) {
        motion_index = a;
      }
    }
    const std::uint64_t seed = realistic_seed(opt.split, opt.seed, motion_index, k);
    const sim::SimConfig c = realistic_window_config(m, opt.windows_s[wi], opt.sources[si], seed, opt.rate_hz);
    const sim::SimOutput s = sim::simulate(c);
    const sim::Truth& t = s.truth;
    Json w;
    w["motion"] = m.name;
    w["window_s"] = opt.windows_s[wi];
    w["orientation"] = sim::to_string(opt.sources[si]);
    w["body"] = k;
    w["seed"] = seed;
    w["truth"] = {{"lever_m", Json::array({t.l_mA[0], t.l_mA[1], t.l_mA[2], t.l_mB[0], t.l_mB[1], t.l_mB[2], t.l_nB[0],
                                           t.l_nB[1], t.l_nB[2], t.l_nC[0], t.l_nC[1], t.l_nC[2]})},
                  {"knee_hinge", t.knee_hinge},
                  {"knee_convention", t.knee_hinge ? "seel_closest_point" : "anatomical"},
                  {"knee_axis_B", t.knee_axis_B},
                  {"knee_axis_C", t.knee_axis_C},
                  {"hip_axis_B", t.hip_axis_B},
                  {"closest_point_shift_m", t.closest_point_shift_m},
                  {"thigh_length_m", t.thigh_length_m}};
    Json motion_on_segment;
    for (std::size_t imu = 0; imu < io::kImuCount; ++imu) {
      const sim::ImuRecordingTruth& r = t.recording[imu];
      motion_on_segment[std::string(1, io::kImuLetters[imu])] = {{"max_m", r.max_displacement_m},
                                                                 {"rms_m", r.rms_displacement_m},
                                                                 {"max_deg", r.max_rotation_deg},
                                                                 {"rms_deg", r.rms_rotation_deg}};
    }
    w["imu_motion_on_segment"] = motion_on_segment;
    w["displacement_floor"] = errors_json(displacement_floor(t));
    Json est = Json::object();
    for (const RealisticEstimator& e : estimators) {
      const WindowEstimate r = e.run(s.rec);
      Json j;
      j["status"] = r.status;
      const bool solved = r.status.rfind("error", 0) != 0;
      if (solved) {
        j.update(errors_json(errors_against_truth(unstack(r.lever_m), t)));
      } else {
        j.update({{"rmse_m", nullptr}, {"rmse_3d_m", nullptr}, {"hip_rmse_m", nullptr}, {"knee_perp_rmse_m", nullptr}});
      }
      j["lever_m"] = array12(r.lever_m);
      j["sigma_m"] = array12(r.sigma_m);
      j["excitation"] = {{"hip", r.excitation_hip}, {"knee", r.excitation_knee}};
      j["iterations"] = r.iterations;
      j["details"] = r.details;
      est[e.name] = j;
    }
    w["estimates"] = est;
    windows[job] = w;
    const std::size_t d = done.fetch_add(1) + 1;
    if (opt.progress) {
      opt.progress(d, total, "realistic " + m.name);
    }
  });
  Json out;
  Json names = Json::array();
  for (const RealisticEstimator& e : estimators) {
    names.push_back(e.name);
  }
  Json motions = Json::array();
  for (const RealisticMotion& m : opt.motions) {
    motions.push_back(m.name);
  }
  Json sources = Json::array();
  for (const sim::OrientationSource s : opt.sources) {
    sources.push_back(sim::to_string(s));
  }
  out["meta"] = {{"quick", opt.quick},
                 {"default_estimator", calib::to_string(calib::CalibOptions<double>{}.method)},
                 {"split", to_string(opt.split)},
                 {"seed", opt.seed},
                 {"bodies", opt.bodies},
                 {"windows_s", opt.windows_s},
                 {"orientation_sources", sources},
                 {"motions", motions},
                 {"estimators", names},
                 {"rate_hz", opt.rate_hz},
                 {"threads", opt.threads},
                 {"window_count", total},
                 {"elapsed_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count()}};
  out["windows"] = windows;
  out["trust"] = trust_summary(out);
  return out;
}

}  // namespace legcal::eval
