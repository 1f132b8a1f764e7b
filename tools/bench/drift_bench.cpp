// legcal_drift_bench: the drift watch's detection delay and false reports (tools/run bench-drift; release build),
// offline on the simulator's realistic walking (accelerated time: the watch runs on the recording's samples).
//
// Each trial: one subject (seed) walking (--motion walk --preset realistic: soft tissue, wobble, impacts, a knee
// off its hinge, MEMS errors; no per-IMU sample-time offsets or clock drift, which the hub's wired IMUs sampled at
// one instant do not have), calibrated by the host pipeline on its first
// --window-s seconds (the lever arms legcald would push), then the drift watch armed with those lever arms on the
// rest of the stream.
//   slip trials: one IMU (A, B, C in turn) slips --slip-mm distally over 0.5 s at a time drawn uniformly in
//     [warm-up + 5 s, watch - 15 s] of the watch; detected when the watch reports that IMU within --deadline-s;
//     a report of another IMU, or any report before the slip, is a false report.
//   clean trials: the same walking without slips for --clean-s seconds each; every report is false (reports per
//     hour of watched walking).
// Seeds: tune split 1..N (--seed0 1) and report split from 100001 (--seed0 100001), disjoint from the tests'.
//
// usage: legcal_drift_bench [--trials 60] [--clean-trials 30] [--seed0 100001] [--slip-mm 20] [--threshold-mm 10]
//        [--hold-s 1.5] [--tau-s 6] [--prior-mm 20] [--imus ABC] [--truth-lever-arms] [--threads 2]
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "legcal/drift/drift_watch.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/sim/presets.hpp"
#include "legcal/sim/simulator.hpp"
#include "legcal/version.hpp"

namespace {

using legcal::drift::DriftParams;
using legcal::drift::DriftState;
using legcal::drift::DriftWatch;

struct Settings {
  double window_s = 30.0;
  double watch_s = 60.0;
  double clean_s = 120.0;
  double slip_mm = 20.0;
  double deadline_s = 10.0;
  bool truth_lever = false;
  bool trace = false;
  std::string motion = "walk";
  DriftParams<double> params;
};

struct Trial {
  std::uint64_t seed = 0;
  int imu = -1;            ///< -1: clean
  double slip_at_s = 0.0;  ///< watch time of the slip's start
};

struct Outcome {
  bool calibrated = false;
  bool detected = false;     ///< the slipped IMU reported within the deadline
  bool wrong_imu = false;    ///< another IMU reported first
  bool early = false;        ///< a report before the slip
  double delay_s = NAN;      ///< report time minus slip start
  double reported_mm = NAN;  ///< |estimate| at the report
  double watched_s = 0.0;
  int false_reports = 0;
  double calib_rmse_mm = NAN;
};

legcal::LeverArms<double> from_truth(const legcal::sim::Truth& t) {
  legcal::LeverArms<double> l;
  for (int k = 0; k < 3; ++k) {
    l.l_ma_m(k) = t.l_mA[static_cast<std::size_t>(k)];
    l.l_mb_m(k) = t.l_mB[static_cast<std::size_t>(k)];
    l.l_nb_m(k) = t.l_nB[static_cast<std::size_t>(k)];
    l.l_nc_m(k) = t.l_nC[static_cast<std::size_t>(k)];
  }
  return l;
}

Outcome run_trial(const Trial& tr, const Settings& set) {
  using namespace legcal;
  sim::SimConfig c;
  if (!sim::parse_motion(set.motion, &c.motion.emplace())) {
    c.motion = sim::Motion::kWalk;
  }
  c.seed = tr.seed;
  sim::apply_realistic(&c);
  // The hub samples its three wired IMUs at one instant: the recording path's per-IMU clock offsets and drift do
  // not exist on the device path (legcal-hub-sim ignores them too).
  c.sampling = sim::SamplingConfig{};
  const double watch_s = tr.imu < 0 ? set.clean_s : set.watch_s;
  c.duration_s = set.window_s + watch_s;
  if (tr.imu >= 0) {
    sim::StrapSlip s;
    s.imu = tr.imu;
    s.t0_s = set.window_s + tr.slip_at_s;
    s.duration_s = 0.5;
    s.distance_m = 1e-3 * set.slip_mm;
    s.rotation_deg = 0.0;
    c.artefacts.slips.push_back(s);
  }
  const sim::SimOutput out = sim::simulate(c);
  Outcome o;
  // The calibration window: the first window_s seconds.
  io::Recording win = out.rec;
  const auto n_win = static_cast<std::size_t>(std::lower_bound(out.rec.t_s.begin(), out.rec.t_s.end(), set.window_s) -
                                              out.rec.t_s.begin());
  win.t_s.resize(n_win);
  win.rows.resize(n_win);
  LeverArms<double> lever = from_truth(out.truth);
  const LeverArms<double> truth = lever;
  if (!set.truth_lever) {
    host::PipelineOptions<double> po;
    const auto r = host::run_pipeline(win, po);
    if (!r || r->result.status != calib::CalibStatus::kOk) {
      return o;  // the daemon would not have pushed: nothing to watch
    }
    lever = r->result.lever;
  }
  o.calibrated = true;
  o.calib_rmse_mm = 1e3 * std::sqrt((lever.stacked() - truth.stacked()).squaredNorm() / 4.0);
  DriftWatch<double> w;
  const double dt = 1.0 / c.rate_hz;
  w.arm(lever, dt, set.params);
  for (std::size_t k = n_win; k < out.rec.size(); ++k) {
    std::array<Vec3<double>, kImuCount> acc;
    std::array<Vec3<double>, kImuCount> gyr;
    for (std::size_t i = 0; i < kImuCount; ++i) {
      const io::ImuRow& r = out.rec.rows[k][i];
      acc[i] = Vec3<double>(r.acc_mps2[0], r.acc_mps2[1], r.acc_mps2[2]);
      gyr[i] = Vec3<double>(r.gyr_rad_s[0], r.gyr_rad_s[1], r.gyr_rad_s[2]);
    }
    const auto& st = w.push(acc, gyr);
    if (set.trace && (k - n_win) % 100 == 0) {
      std::printf(
          "trace seed %llu t %5.1f state %-10s d_A %5.1f d_B %5.1f d_C %5.1f (z %5.1f %5.1f %5.1f sigma %4.1f %4.1f "
          "%4.1f) rms %.3f %.3f\n",
          static_cast<unsigned long long>(tr.seed), st.watched_s, drift::to_string(st.state),
          1e3 * st.displacement_m[0].norm(), 1e3 * st.displacement_m[1].norm(), 1e3 * st.displacement_m[2].norm(),
          st.z[0], st.z[1], st.z[2], 1e3 * st.displacement_sigma_m[0], 1e3 * st.displacement_sigma_m[1],
          1e3 * st.displacement_sigma_m[2], st.residual_rms_mps2[0], st.residual_rms_mps2[1]);
    }
    if (st.state == DriftState::kSlipped) {
      const double t = st.moved_at_s;
      if (tr.imu < 0 || t < tr.slip_at_s) {
        ++o.false_reports;
        o.early = tr.imu >= 0;
      } else if (st.moved_imu != tr.imu) {
        o.wrong_imu = true;
        ++o.false_reports;
      } else {
        o.delay_s = t - tr.slip_at_s;
        o.detected = o.delay_s <= set.deadline_s;
        o.reported_mm = 1e3 * st.moved_by_m.norm();
      }
      if (tr.imu >= 0) {
        break;  // a slip trial ends at the first report
      }
      // Clean trial: a user told of a slip refits the strap and recalibrates; the watch starts again here.
      w.arm(lever, dt, set.params);
    }
  }
  o.watched_s = w.status().watched_s;
  if (tr.imu < 0) {
    o.watched_s = watch_s;
  }
  return o;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) {
    return NAN;
  }
  std::sort(v.begin(), v.end());
  const double x = p * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(x));
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (x - static_cast<double>(i)) * (v[j] - v[i]);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"legcal_drift_bench: drift watch detection delay and false reports on simulated walking"};
  app.set_version_flag("--version", std::string("legcal_drift_bench ") + legcal::version::kString);
  Settings set;
  int trials = 60;
  int clean_trials = 30;
  std::uint64_t seed0 = 100001;
  std::string imus = "ABC";
  int threads = 2;
  double threshold_mm = 1e3 * set.params.threshold_m;
  double prior_mm = 1e3 * set.params.prior_sigma_m;
  double max_sigma_mm = 1e3 * set.params.max_sigma_m;
  bool report_pelvis = false;
  bool three_d = false;
  app.add_option("--trials", trials, "Slip trials (IMUs in turn)")->capture_default_str();
  app.add_option("--clean-trials", clean_trials, "Trials without a slip")->capture_default_str();
  app.add_option("--clean-s", set.clean_s, "Watched seconds per clean trial")->capture_default_str();
  app.add_option("--watch-s", set.watch_s, "Watched seconds per slip trial")->capture_default_str();
  app.add_option("--seed0", seed0, "First seed")->capture_default_str();
  app.add_option("--slip-mm", set.slip_mm, "Slip distance")->capture_default_str();
  app.add_option("--deadline-s", set.deadline_s, "A report later than this after the slip is a miss")
      ->capture_default_str();
  app.add_option("--imus", imus, "Which IMUs slip (letters)")->capture_default_str();
  app.add_option("--threshold-mm", threshold_mm, "Watch threshold")->capture_default_str();
  app.add_option("--hold-s", set.params.hold_s, "Watch hold time")->capture_default_str();
  app.add_option("--tau-s", set.params.time_constant_s, "Watch time constant")->capture_default_str();
  app.add_option("--prior-mm", prior_mm, "Watch prior sigma")->capture_default_str();
  app.add_option("--warmup-s", set.params.warmup_s, "Watch warm-up")->capture_default_str();
  app.add_option("--smooth-s", set.params.smoothing_s, "Watch smoothing window")->capture_default_str();
  app.add_option("--huber-k", set.params.huber_k, "Watch Huber threshold (sigmas)")->capture_default_str();
  app.add_option("--min-z", set.params.min_z, "Watch significance")->capture_default_str();
  app.add_option("--max-sigma-mm", max_sigma_mm, "Watch observability bound")->capture_default_str();
  app.add_flag("--report-pelvis", report_pelvis, "Let the watch report the pelvis IMU too");
  app.add_flag("--3d", three_d, "Test the 3-D displacement instead of the along-segment component");
  app.add_flag("--truth-lever-arms", set.truth_lever, "Watch against the true lever arms instead of a calibration");
  app.add_option("--motion", set.motion, "Motion (legcal-lab simulate --motion)")->capture_default_str();
  app.add_flag("--trace", set.trace, "Print the watch's state every second");
  app.add_option("--threads", threads, "Trials at once")->check(CLI::Range(1, 8))->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  set.params.threshold_m = 1e-3 * threshold_mm;
  set.params.prior_sigma_m = 1e-3 * prior_mm;
  set.params.max_sigma_m = 1e-3 * max_sigma_mm;
  set.params.along_segment = !three_d;
  if (report_pelvis) {
    set.params.report_mask = 0b111;
  }

  std::vector<Trial> list;
  std::vector<int> imu_list;
  for (const char ch : imus) {
    if (ch >= 'A' && ch <= 'C') {
      imu_list.push_back(ch - 'A');
    }
  }
  if (imu_list.empty()) {
    std::fprintf(stderr, "--imus: no IMU\n");
    return 2;
  }
  const double t_lo = set.params.warmup_s + 5.0;
  const double t_hi = set.watch_s - set.deadline_s - 5.0;
  for (int k = 0; k < trials; ++k) {
    Trial t;
    t.seed = seed0 + static_cast<std::uint64_t>(k);
    t.imu = imu_list[static_cast<std::size_t>(k) % imu_list.size()];
    // A fixed low-discrepancy spread of slip times over the allowed span (golden ratio), not tuned per seed.
    const double u = std::fmod(0.5 + 0.6180339887498949 * static_cast<double>(k), 1.0);
    t.slip_at_s = t_lo + u * std::max(0.0, t_hi - t_lo);
    list.push_back(t);
  }
  for (int k = 0; k < clean_trials; ++k) {
    Trial t;
    t.seed = seed0 + 50000 + static_cast<std::uint64_t>(k);
    list.push_back(t);
  }
  std::vector<Outcome> res(list.size());
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (int w = 0; w < threads; ++w) {
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < list.size(); i = next++) {
        res[i] = run_trial(list[i], set);
      }
    });
  }
  for (auto& t : pool) {
    t.join();
  }
  std::printf("drift watch: threshold %.1f mm, hold %.1f s, tau %.1f s, prior %.1f mm, warm-up %.0f s; %s\n",
              threshold_mm, set.params.hold_s, set.params.time_constant_s, prior_mm, set.params.warmup_s,
              set.truth_lever ? "true lever arms" : "lever arms from the pipeline on the first 30 s");
  std::printf("slip trials: %d (%.0f mm over 0.5 s, IMUs %s, seeds %llu..), clean: %d x %.0f s (seeds %llu..)\n",
              trials, set.slip_mm, imus.c_str(), static_cast<unsigned long long>(seed0), clean_trials, set.clean_s,
              static_cast<unsigned long long>(seed0 + 50000));
  const char* names = "ABC";
  for (const int imu : imu_list) {
    int n = 0;
    int cal = 0;
    int det = 0;
    int wrong = 0;
    int early = 0;
    std::vector<double> delays;
    std::vector<double> sizes;
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (list[i].imu != imu) {
        continue;
      }
      ++n;
      if (!res[i].calibrated) {
        continue;
      }
      ++cal;
      det += res[i].detected ? 1 : 0;
      wrong += res[i].wrong_imu ? 1 : 0;
      early += res[i].early ? 1 : 0;
      if (std::isfinite(res[i].delay_s)) {
        delays.push_back(res[i].delay_s);
        sizes.push_back(res[i].reported_mm);
      }
    }
    std::printf(
        "  IMU %c: %d trials, %d calibrated ok; reported within %.0f s: %d (%.1f %%); delay median %.1f s, p90 "
        "%.1f s, max %.1f s; estimate at report median %.1f mm; wrong IMU %d, report before the slip %d\n",
        names[imu], n, cal, set.deadline_s, det, cal > 0 ? 100.0 * det / cal : 0.0, percentile(delays, 0.5),
        percentile(delays, 0.9), delays.empty() ? NAN : *std::max_element(delays.begin(), delays.end()),
        percentile(sizes, 0.5), wrong, early);
  }
  double hours = 0.0;
  int false_reports = 0;
  int cal = 0;
  std::vector<double> cal_err;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (res[i].calibrated) {
      cal_err.push_back(res[i].calib_rmse_mm);
    }
    if (list[i].imu >= 0 || !res[i].calibrated) {
      continue;
    }
    ++cal;
    hours += res[i].watched_s / 3600.0;
    false_reports += res[i].false_reports;
  }
  std::printf("clean walking: %d trials calibrated ok, %.2f h watched, %d false reports (%.2f per hour)\n", cal, hours,
              false_reports, hours > 0 ? false_reports / hours : NAN);
  std::printf("calibration RMSE of the watched lever arms: median %.1f mm, p90 %.1f mm\n", percentile(cal_err, 0.5),
              percentile(cal_err, 0.9));
  return 0;
}
