// legcal_fusion_gait_bench: the relative orientations pelvis-thigh (A-B) and thigh-shank (B-C) that the hub's
// streaming filter (common/fusion, float, causal) and the host window smoother (host/fusion, double,
// forward-backward-forward) estimate from simulated raw IMU data, against the simulator's true orientations.
// Walking and running, the realistic body (soft tissue, wobble, impacts, a knee off its hinge), consumer-MEMS
// sensor errors, 100 Hz; 9D, 6D (each IMU's heading offset against the truth removed: a 6D filter has no heading
// reference) and 9D with magnetic-disturbance episodes. Prints RMS and max of the error angle per condition and
// the mean magnitude of each filter's final gyro-bias error.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "legcal/fusion/fusion.hpp"
#include "legcal/host/smoother.hpp"
#include "legcal/sim/presets.hpp"
#include "legcal/sim/simulator.hpp"

namespace {

using namespace legcal;
using Qd = Quat<double>;
constexpr double kDeg = 180.0 / 3.14159265358979323846;

enum class Cond { k9d, k6d, kMagDisturbed };
const char* cond_name(Cond c) {
  return c == Cond::k9d ? "9d" : c == Cond::k6d ? "6d" : "9d-mag-disturbed";
}

struct Series {
  std::array<std::vector<Qd>, 3> q;
};

Qd row_quat(const io::ImuRow& r) {
  return Qd(r.quat_wxyz[0], r.quat_wxyz[1], r.quat_wxyz[2], r.quat_wxyz[3]).normalized();
}

/// Rotates each IMU's estimate about the global vertical by its mean heading offset from the truth.
void align_heading(Series* est, const Series& truth) {
  for (std::size_t s = 0; s < 3; ++s) {
    double c = 0.0;
    double sn = 0.0;
    for (std::size_t i = 0; i < est->q[s].size(); ++i) {
      const Qd d = truth.q[s][i] * est->q[s][i].conjugate();
      const double yaw = 2.0 * std::atan2(d.z(), d.w());
      c += std::cos(yaw);
      sn += std::sin(yaw);
    }
    const double h = 0.5 * std::atan2(sn, c);
    const Qd rz(std::cos(h), 0.0, 0.0, std::sin(h));
    for (Qd& q : est->q[s]) {
      q = (rz * q).normalized();
    }
  }
}

struct Err {
  double rms_ab = 0.0, max_ab = 0.0, rms_bc = 0.0, max_bc = 0.0;
};

Err relative_errors(const Series& est, const Series& truth, std::size_t skip) {
  Err e;
  std::size_t n = 0;
  for (std::size_t i = skip; i < truth.q[0].size(); ++i) {
    for (std::size_t j = 0; j < 2; ++j) {
      const Qd rel_e = est.q[j].at(i).conjugate() * est.q[j + 1].at(i);
      const Qd rel_t = truth.q[j][i].conjugate() * truth.q[j + 1][i];
      const Qd d = rel_t.conjugate() * rel_e;
      const double ang = 2.0 * std::acos(std::min(1.0, std::abs(d.w()))) * kDeg;
      (j == 0 ? e.rms_ab : e.rms_bc) += ang * ang;
      double& mx = j == 0 ? e.max_ab : e.max_bc;
      mx = std::max(mx, ang);
    }
    ++n;
  }
  e.rms_ab = std::sqrt(e.rms_ab / static_cast<double>(n));
  e.rms_bc = std::sqrt(e.rms_bc / static_cast<double>(n));
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Relative orientation of the hub filter and the host smoother on simulated gait"};
  int seed_from = 1;
  int seed_count = 4;
  double duration_s = 60.0;
  double skip_s = 5.0;
  std::vector<std::string> motions = {"walk", "run"};
  bool no_smoother = false;
  app.add_option("--seed-from", seed_from, "first seed (tune on 1-4, report on 101-108)");
  app.add_option("--seeds", seed_count, "number of seeds per motion");
  app.add_option("--duration", duration_s, "seconds simulated per seed");
  app.add_option("--skip", skip_s, "seconds at the start left out of the errors (filter start-up)");
  app.add_option("--motions", motions, "motions (walk, run, ...)");
  app.add_flag("--no-smoother", no_smoother, "the hub filter only");
  fusion::Params<float> params;
  app.add_option("--tau-acc", params.tau_acc_s, "filter parameter tau_acc_s");
  app.add_option("--tau-mag", params.tau_mag_s, "filter parameter tau_mag_s");
  app.add_option("--sigma-motion", params.bias_sigma_motion_deg_s, "filter parameter bias_sigma_motion_deg_s");
  app.add_option("--motion-acc-th", params.bias_motion_acc_th_mps2, "filter parameter bias_motion_acc_th_mps2");
  app.add_option("--motion-gyr-th", params.bias_motion_gyr_th_deg_s, "filter parameter bias_motion_gyr_th_deg_s");
  CLI11_PARSE(app, argc, argv);

#ifndef LEGCAL_GAIT_BENCH_HUB_ONLY
  const fusion::Params<double> params_d = host::params_double(params);
#else
  no_smoother = true;  // built against another filter version: the hub filter only
#endif
  std::printf("relative orientation error [deg] against the truth, RMS / max over t >= %.0f s of %.0f s, seeds %d-%d\n",
              skip_s, duration_s, seed_from, seed_from + seed_count - 1);
  std::printf("%-6s %-17s | %-8s | %6s %6s %6s %6s | %9s\n", "motion", "condition", "filter", "A-B rms", "max",
              "B-C rms", "max", "bias err");
  for (const std::string& mname : motions) {
    sim::Motion motion;
    if (!sim::parse_motion(mname, &motion)) {
      std::fprintf(stderr, "unknown motion %s\n", mname.c_str());
      return 2;
    }
    for (const Cond cond : {Cond::k9d, Cond::k6d, Cond::kMagDisturbed}) {
      for (int pass = 0; pass < (no_smoother ? 1 : 2); ++pass) {
        Err sum;
        double bias_err_sum = 0.0;
        for (int k = 0; k < seed_count; ++k) {
          sim::SimConfig c;
          c.motion = motion;
          c.seed = static_cast<std::uint64_t>(seed_from + k);
          c.duration_s = duration_s;
          c.rate_hz = 100.0;
          sim::apply_realistic_body(&c);
          c.noise = sim::consumer_mems(c.rate_hz);
          sim::apply_orientation_source(
              cond == Cond::kMagDisturbed ? sim::OrientationSource::kMagDisturbed : sim::OrientationSource::kTrue,
              duration_s, &c.noise);
          c.with_mag = cond != Cond::k6d;
          const sim::SimOutput out = sim::simulate(c);
          sim::SimConfig ct = c;
          sim::apply_orientation_source(sim::OrientationSource::kTrue, duration_s, &ct.noise);
          ct.noise.mag_disturbance_episodes = 0;
          const sim::SimOutput tr = cond == Cond::kMagDisturbed ? sim::simulate(ct) : out;
          const std::size_t n = out.rec.size();
          Series truth;
          Series est;
          for (std::size_t s = 0; s < 3; ++s) {
            truth.q[s].resize(n);
            for (std::size_t i = 0; i < n; ++i) {
              truth.q[s][i] = row_quat(tr.rec.rows[i][s]);
            }
          }
          for (std::size_t s = 0; s < 3; ++s) {
            std::vector<Vec3<double>> gyr(n), acc(n), mag;
            for (std::size_t i = 0; i < n; ++i) {
              const io::ImuRow& r = out.rec.rows[i][s];
              gyr[i] = Vec3<double>(r.gyr_rad_s[0], r.gyr_rad_s[1], r.gyr_rad_s[2]);
              acc[i] = Vec3<double>(r.acc_mps2[0], r.acc_mps2[1], r.acc_mps2[2]);
              if (c.with_mag) {
                mag.emplace_back(r.mag_ut[0], r.mag_ut[1], r.mag_ut[2]);
              }
            }
            Vec3<double> bias = Vec3<double>::Zero();
            if (pass == 0) {
              auto f = *fusion::OrientationFilter<float>::make(params, 0.01F);
              est.q[s].resize(n);
              for (std::size_t i = 0; i < n; ++i) {
                const auto r = c.with_mag ? f.update(gyr[i].cast<float>(), acc[i].cast<float>(), mag[i].cast<float>())
                                          : f.update(gyr[i].cast<float>(), acc[i].cast<float>());
                static_cast<void>(r);
                est.q[s][i] = (c.with_mag ? f.quat_9d() : f.quat_6d()).cast<double>();
              }
              bias = f.bias_rad_s().cast<double>();
            } else {
#ifndef LEGCAL_GAIT_BENCH_HUB_ONLY
              host::SmootherStats st;
              est.q[s] = host::smooth_imu(gyr, acc, mag, 0.01, params_d, &st);
              bias = st.bias_rad_s;
#endif
            }
            // The truth's gyro bias: the mean of measured minus true rate is not available here, so the bias
            // error is against the mean residual rate of the whole window (the sensor's constant bias and
            // scale-error mean).
            Vec3<double> mean_err = Vec3<double>::Zero();
            for (std::size_t i = 1; i + 1 < n; ++i) {
              const Qd dq = truth.q[s][i].conjugate() * truth.q[s][i + 1];
              const Eigen::AngleAxisd aa(dq);
              const Vec3<double> w_true = aa.axis() * aa.angle() / 0.01;
              mean_err += 0.5 * (gyr[i] + gyr[i + 1]) - w_true;
            }
            mean_err /= static_cast<double>(n - 2);
            bias_err_sum += (bias - mean_err).norm() * kDeg;
          }
          if (cond == Cond::k6d) {
            align_heading(&est, truth);
          }
          const Err e = relative_errors(est, truth, static_cast<std::size_t>(skip_s * c.rate_hz));
          sum.rms_ab += e.rms_ab;
          sum.rms_bc += e.rms_bc;
          sum.max_ab = std::max(sum.max_ab, e.max_ab);
          sum.max_bc = std::max(sum.max_bc, e.max_bc);
        }
        const double m = static_cast<double>(seed_count);
        std::printf("%-6s %-17s | %-8s | %6.2f %6.2f %6.2f %6.2f | %6.3f d/s\n", mname.c_str(), cond_name(cond),
                    pass == 0 ? "hub" : "smoother", sum.rms_ab / m, sum.max_ab, sum.rms_bc / m, sum.max_bc,
                    bias_err_sum / (3.0 * m));
        std::fflush(stdout);
      }
    }
  }
  std::printf(
      "RMS: mean over seeds; max: over seeds and samples; bias err: |final estimate - window-mean gyro error|, "
      "mean over IMUs and seeds\n");
  return 0;
}
