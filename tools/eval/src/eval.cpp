// The experiments of `legcal-lab eval`. Every window is simulated, preprocessed once per pipeline and calibrated by
// each estimator; jobs run on a small thread pool and write into their own result slots, so the output does not
// depend on the number of threads.
#include "legcal/eval/eval.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "legcal/host/calibration.hpp"
#include "legcal/host/fuse.hpp"
#include "pool.hpp"

namespace legcal::eval {
namespace {

using Vec3d = Eigen::Vector3d;

Vec3d to_vec(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}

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
  throw std::invalid_argument("unknown method " + name);
}

calib::PreprocessOptions<double> preprocess_options(Pipeline p) {
  calib::PreprocessOptions<double> o;
  if (p == Pipeline::kPaper) {
    o.differentiator = calib::Differentiator::kFivePoint;
    o.smooth_signals = false;
    o.output_rate_hz = 10.0;
  }
  return o;
}

/// The paper's "relative (13)" is the plain least-squares solution of (13): no hinge convention, no robust loss.
/// The Seel methods follow their definitions (the corrected one applies (12) whatever the knee).
calib::CalibOptions<double> calib_options(const std::string& method) {
  calib::CalibOptions<double> o;
  o.method = method_from_name(method);
  return o;
}

sim::SimConfig make_config(const Options& opt, int type, std::uint64_t seed, Condition cond) {
  sim::SimConfig c;
  c.motion_type = type;
  c.seed = seed;
  c.duration_s = opt.duration_s;
  c.rate_hz = opt.rate_hz;
  const sim::NoiseConfig mems = sim::consumer_mems(opt.rate_hz);
  switch (cond) {
    case Condition::kPaper:
      c.noise.gyr_noise_rad_s = mems.gyr_noise_rad_s;
      c.noise.acc_noise_mps2 = mems.acc_noise_mps2;
      break;
    case Condition::kMems:
      c.noise = mems;
      c.noise.ori_tilt_rw_deg_sqrt_s = 0.0;
      c.noise.ori_heading_offset_deg = 0.0;
      break;
    case Condition::kMemsDrift: c.noise = mems; break;
    case Condition::kMemsFused:
      c.noise = mems;
      c.noise.ori_tilt_rw_deg_sqrt_s = 0.0;  // the orientations are replaced by the filter's
      c.noise.ori_heading_offset_deg = 0.0;
      break;
  }
  c.with_mag = cond == Condition::kMemsFused;  // only the filter reads it
  return c;
}

std::uint64_t config_seed(const Options& opt, int type, int index) {
  // Distinct streams per type and configuration; splitmix64 mixing so that neighbouring seeds differ widely.
  constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15U;
  constexpr std::uint64_t kMix1 = 0xBF58476D1CE4E5B9U;
  constexpr std::uint64_t kMix2 = 0x94D049BB133111EBU;
  std::uint64_t z = opt.seed * kGolden;
  z += static_cast<std::uint64_t>(static_cast<std::uint32_t>(type)) * kMix1;
  z += static_cast<std::uint64_t>(static_cast<std::uint32_t>(index)) + 1U;
  z = (z ^ (z >> 30U)) * kMix1;
  z = (z ^ (z >> 27U)) * kMix2;
  return z ^ (z >> 31U);
}

struct Prepared {
  std::vector<KinFrame<double>> frames;
  double rate_hz = 0.0;
  bool has_orientation = false;
};

Prepared prepare(const host::FrameWindow<double>& w, Pipeline p) {
  const calib::PreprocessOptions<double> po = preprocess_options(p);
  Prepared out;
  out.frames.resize(calib::preprocess_max_output(w.frames.size()));
  const auto n = calib::preprocess<double>(Span<const KinFrame<double>>(w.frames.data(), w.frames.size()), w.rate_hz,
                                           po, Span<KinFrame<double>>(out.frames));
  if (!n) {
    throw std::runtime_error(std::string("preprocessing: ") + calib::to_string(n.error()));
  }
  out.frames.resize(*n);
  out.rate_hz = po.output_rate_hz > 0.0 ? po.output_rate_hz : w.rate_hz;
  out.has_orientation = w.has_orientation;
  return out;
}

std::array<std::array<double, 3>, 4> lever_arrays(const LeverArms<double>& l) {
  std::array<std::array<double, 3>, 4> out{};
  const Vec3<double>* v[4] = {&l.l_ma_m, &l.l_mb_m, &l.l_nb_m, &l.l_nc_m};
  for (std::size_t k = 0; k < 4; ++k) {
    out[k] = {(*v[k])(0), (*v[k])(1), (*v[k])(2)};
  }
  return out;
}

Errors solve_and_score(const Prepared& p, const calib::CalibOptions<double>& co, const sim::Truth& truth,
                       calib::CalibResult<double>* out = nullptr) {
  const calib::CalibResult<double> r = calib::calibrate<double>(
      Span<const KinFrame<double>>(p.frames.data(), p.frames.size()), p.rate_hz, p.has_orientation, co);
  Errors e = errors_against_truth(lever_arrays(r.lever), truth);
  e.status = calib::to_string(r.status);
  e.iterations = r.iterations;
  if (out != nullptr) {
    *out = r;
  }
  return e;
}

struct SimWindow {
  sim::SimOutput sim;
  host::FrameWindow<double> window;
};

SimWindow simulate_window(const sim::SimConfig& c, bool fuse = false) {
  SimWindow s;
  s.sim = sim::simulate(c);
  if (fuse) {
    const auto report = host::fuse_recording(&s.sim.rec, host::FusionMode::k9d, fusion::Params<float>{});
    if (!report) {
      throw std::runtime_error("fusion of the simulated window failed: " + report.error());
    }
  }
  auto w = host::to_frames<double>(s.sim.rec);
  if (!w) {
    throw std::runtime_error("simulated window rejected: " + w.error());
  }
  s.window = std::move(*w);
  return s;
}

nlohmann::ordered_json errors_json(const Errors& e) {
  return {{"rmse_m", e.rmse_m},         {"rmse_3d_m", e.rmse_3d_m},
          {"hip_rmse_m", e.hip_rmse_m}, {"knee_perp_rmse_m", e.knee_perp_rmse_m},
          {"status", e.status},         {"iterations", e.iterations}};
}

}  // namespace

const char* to_string(Condition c) noexcept {
  switch (c) {
    case Condition::kPaper: return "paper";
    case Condition::kMems: return "mems";
    case Condition::kMemsDrift: return "mems_drift";
    case Condition::kMemsFused: return "mems_fused";
  }
  return "?";
}

std::vector<Estimator> fig5_estimators() {
  std::vector<Estimator> e;
  for (const char* m : {"seel", "seel-corrected", "relative", "coupled"}) {
    e.push_back({std::string(m) + " (paper)", m, Pipeline::kPaper});
  }
  for (const char* m : {"seel", "seel-corrected", "relative", "coupled"}) {
    e.push_back({std::string(m) + " (legcal)", m, Pipeline::kLegcal});
  }
  e.push_back({"legcal best", "auto", Pipeline::kLegcal});
  return e;
}

Errors errors_against_truth(const std::array<std::array<double, 3>, 4>& estimate, const sim::Truth& truth) {
  const std::array<Vec3d, 4> tru = {to_vec(truth.l_mA), to_vec(truth.l_mB), to_vec(truth.l_nB), to_vec(truth.l_nC)};
  const Vec3d axis_b = to_vec(truth.knee_axis_B).normalized();
  const Vec3d axis_c = to_vec(truth.knee_axis_C).normalized();
  double sum_main = 0.0;
  double sum_3d = 0.0;
  double sum_hip = 0.0;
  double sum_knee = 0.0;
  for (std::size_t k = 0; k < 4; ++k) {
    const Vec3d e = to_vec(estimate[k]) - tru[k];
    sum_3d += e.squaredNorm();
    if (k < 2) {
      sum_main += e.squaredNorm();
      sum_hip += e.squaredNorm();
    } else {
      const Vec3d& ax = k == 2 ? axis_b : axis_c;
      const double perp2 = (e - e.dot(ax) * ax).squaredNorm();
      sum_main += perp2;
      sum_knee += perp2;
    }
  }
  Errors out;
  out.rmse_m = std::sqrt(sum_main / 4.0);
  out.rmse_3d_m = std::sqrt(sum_3d / 4.0);
  out.hip_rmse_m = std::sqrt(sum_hip / 2.0);
  out.knee_perp_rmse_m = std::sqrt(sum_knee / 2.0);
  return out;
}

Options quick_options(Options o) {
  o.quick = true;
  o.configurations = 4;
  o.fig4_mountings = 3;
  o.fig6_initials = 8;
  o.duration_s = 40.0;
  return o;
}

nlohmann::ordered_json run_all(const Options& opt) {
  if (opt.configurations < 1 || opt.fig4_mountings < 1 || opt.fig6_initials < 1) {
    throw std::invalid_argument("configurations, mountings and initial values must be at least 1");
  }
  const auto t_start = std::chrono::steady_clock::now();
  const unsigned threads = opt.threads > 0 ? opt.threads : std::max(1U, std::thread::hardware_concurrency());
  const std::vector<Estimator> est = fig5_estimators();
  const std::array<int, 2> types = {1, 2};
  const std::array<Condition, 4> conditions = {Condition::kPaper, Condition::kMems, Condition::kMemsDrift,
                                               Condition::kMemsFused};
  const auto n_cfg = static_cast<std::size_t>(opt.configurations);
  const auto n_mount = static_cast<std::size_t>(opt.fig4_mountings);
  const auto n_init = static_cast<std::size_t>(opt.fig6_initials);

  // Fig. 5 jobs: type x condition x configuration. Fig. 4 jobs: mountings. Fig. 6 jobs: type x estimator.
  const std::size_t n_fig5 = types.size() * conditions.size() * n_cfg;
  const std::vector<Estimator> fig6_est = {{"seel (paper)", "seel", Pipeline::kPaper},
                                           {"coupled (paper)", "coupled", Pipeline::kPaper},
                                           {"seel (legcal)", "seel", Pipeline::kLegcal},
                                           {"coupled (legcal)", "coupled", Pipeline::kLegcal}};
  const std::size_t n_fig6 = types.size() * fig6_est.size();
  const std::size_t total = n_fig5 + n_mount + n_fig6;

  std::vector<std::vector<Errors>> fig5(n_fig5);
  std::vector<sim::Table1> table1(n_fig5);
  std::vector<std::array<Errors, 4>> fig4(n_mount);
  struct Fig6Run {
    Errors err;
    std::array<double, 12> x{};
  };
  std::vector<std::vector<Fig6Run>> fig6(n_fig6);
  std::vector<sim::Truth> fig6_truth(types.size());

  std::atomic<std::size_t> done{0};
  auto report = [&](const std::string& what) {
    const std::size_t d = done.fetch_add(1) + 1;
    if (opt.progress) {
      opt.progress(d, total, what);
    }
  };

  detail::run_pool(total, threads, [&](std::size_t job) {
    if (job < n_fig5) {
      const std::size_t ti = job / (conditions.size() * n_cfg);
      const std::size_t ci = (job / n_cfg) % conditions.size();
      const std::size_t k = job % n_cfg;
      const int type = types[ti];
      const sim::SimConfig c = make_config(opt, type, config_seed(opt, type, static_cast<int>(k)), conditions[ci]);
      const SimWindow s = simulate_window(c, conditions[ci] == Condition::kMemsFused);
      table1[job] = sim::table1_statistic(s.sim.rec);
      const Prepared paper = prepare(s.window, Pipeline::kPaper);
      const Prepared ours = prepare(s.window, Pipeline::kLegcal);
      for (const Estimator& e : est) {
        fig5[job].push_back(
            solve_and_score(e.pipeline == Pipeline::kPaper ? paper : ours, calib_options(e.method), s.sim.truth));
      }
      report("fig5 type " + std::to_string(type) + " " + to_string(conditions[ci]));
      return;
    }
    job -= n_fig5;
    if (job < n_mount) {
      // Fig. 4: type 2, the mounting free to take any in-plane orientation, the paper's noise.
      sim::SimConfig c = make_config(opt, 2, config_seed(opt, 4, static_cast<int>(job)), Condition::kPaper);
      c.mount_in_plane_max_deg = 180.0;
      const SimWindow s = simulate_window(c);
      const Prepared paper = prepare(s.window, Pipeline::kPaper);
      const Prepared ours = prepare(s.window, Pipeline::kLegcal);
      fig4[job] = {solve_and_score(paper, calib_options("seel"), s.sim.truth),
                   solve_and_score(paper, calib_options("relative"), s.sim.truth),
                   solve_and_score(ours, calib_options("seel"), s.sim.truth),
                   solve_and_score(ours, calib_options("relative"), s.sim.truth)};
      report("fig4");
      return;
    }
    job -= n_mount;
    // Fig. 6: one configuration per type with the paper's hip lever arms; random starts in a +-0.3 m box.
    const std::size_t ti = job / fig6_est.size();
    const Estimator& e = fig6_est[job % fig6_est.size()];
    // The mems condition: with sensor bias and scale errors Seel's non-convex problem shows its local minima.
    sim::SimConfig c = make_config(opt, types[ti], config_seed(opt, 6, types[ti]), Condition::kMems);
    c.l_mA = std::array<double, 3>{0.05, 0.09, 0.03};
    c.l_mB = std::array<double, 3>{-0.17, 0.004, 0.03};
    const SimWindow s = simulate_window(c);
    if (job % fig6_est.size() == 0) {
      fig6_truth[ti] = s.sim.truth;
    }
    const Prepared p = prepare(s.window, e.pipeline);
    // The same starts for every estimator of a type: the comparison is start for start.
    std::mt19937_64 rng(config_seed(opt, 60, types[ti]));
    std::uniform_real_distribution<double> box(-0.3, 0.3);
    for (std::size_t i = 0; i < n_init; ++i) {
      calib::CalibOptions<double> co = calib_options(e.method);
      VecN<double, 12> x0;
      for (int j = 0; j < 12; ++j) {
        x0(j) = box(rng);
      }
      co.initial = LeverArms<double>::from_stacked(x0);
      co.coupled_from_initial = true;
      co.max_iterations = 200;
      calib::CalibResult<double> r;
      Fig6Run run;
      run.err = solve_and_score(p, co, s.sim.truth, &r);
      const VecN<double, 12> x = r.lever.stacked();
      for (int j = 0; j < 12; ++j) {
        run.x[static_cast<std::size_t>(j)] = x(j);
      }
      fig6[job].push_back(run);
    }
    report("fig6 type " + std::to_string(types[ti]) + " " + e.name);
  });

  nlohmann::ordered_json out;
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  out["meta"] = {{"quick", opt.quick},
                 {"configurations", opt.configurations},
                 {"fig4_mountings", opt.fig4_mountings},
                 {"fig6_initials", opt.fig6_initials},
                 {"duration_s", opt.duration_s},
                 {"rate_hz", opt.rate_hz},
                 {"seed", opt.seed},
                 {"threads", threads},
                 {"elapsed_s", elapsed_s}};

  // Table 1: mean over the paper-condition Fig. 5 windows of each type (noise barely changes it).
  nlohmann::ordered_json t1;
  for (std::size_t ti = 0; ti < types.size(); ++ti) {
    sim::Table1 mean{};
    for (std::size_t k = 0; k < n_cfg; ++k) {
      const sim::Table1& t = table1[(ti * conditions.size()) * n_cfg + k];
      for (std::size_t s = 0; s < io::kImuCount; ++s) {
        for (std::size_t p = 0; p < 3; ++p) {
          mean[s][p] += t[s][p] / static_cast<double>(n_cfg);
        }
      }
    }
    nlohmann::ordered_json per_imu;
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      per_imu[std::string(1, io::kImuLetters[s])] = mean[s];
    }
    t1["type" + std::to_string(types[ti])] = per_imu;
  }
  out["table1"] = t1;

  nlohmann::ordered_json f4 = nlohmann::ordered_json::array();
  const char* fig4_names[4] = {"seel (paper)", "relative (paper)", "seel (legcal)", "relative (legcal)"};
  for (std::size_t m = 0; m < n_mount; ++m) {
    nlohmann::ordered_json row;
    for (std::size_t j = 0; j < 4; ++j) {
      row[fig4_names[j]] = errors_json(fig4[m][j]);
    }
    f4.push_back(row);
  }
  out["fig4"] = f4;

  nlohmann::ordered_json f5;
  for (std::size_t ci = 0; ci < conditions.size(); ++ci) {
    nlohmann::ordered_json per_cond;
    for (std::size_t ti = 0; ti < types.size(); ++ti) {
      nlohmann::ordered_json per_type;
      for (std::size_t j = 0; j < est.size(); ++j) {
        nlohmann::ordered_json runs = nlohmann::ordered_json::array();
        for (std::size_t k = 0; k < n_cfg; ++k) {
          runs.push_back(errors_json(fig5[(ti * conditions.size() + ci) * n_cfg + k][j]));
        }
        per_type[est[j].name] = runs;
      }
      per_cond["type" + std::to_string(types[ti])] = per_type;
    }
    f5[to_string(conditions[ci])] = per_cond;
  }
  out["fig5"] = f5;

  nlohmann::ordered_json f6;
  for (std::size_t ti = 0; ti < types.size(); ++ti) {
    nlohmann::ordered_json per_type;
    for (std::size_t j = 0; j < fig6_est.size(); ++j) {
      const std::vector<Fig6Run>& runs = fig6[ti * fig6_est.size() + j];
      // "The same solution": within 1 mm (every parameter) of the componentwise median of all final values.
      std::array<double, 12> median{};
      for (std::size_t q = 0; q < 12; ++q) {
        std::vector<double> v;
        for (const Fig6Run& r : runs) {
          v.push_back(r.x[q]);
        }
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
        median[q] = v[v.size() / 2];
      }
      nlohmann::ordered_json arr = nlohmann::ordered_json::array();
      for (const Fig6Run& r : runs) {
        double dev = 0.0;
        for (std::size_t q = 0; q < 12; ++q) {
          dev = std::max(dev, std::abs(r.x[q] - median[q]));
        }
        nlohmann::ordered_json jr = errors_json(r.err);
        jr["deviation_from_median_m"] = dev;
        arr.push_back(jr);
      }
      per_type[fig6_est[j].name] = arr;
    }
    per_type["truth_l_mA"] = fig6_truth[ti].l_mA;
    per_type["truth_l_mB"] = fig6_truth[ti].l_mB;
    f6["type" + std::to_string(types[ti])] = per_type;
  }
  out["fig6"] = f6;
  return out;
}

}  // namespace legcal::eval
