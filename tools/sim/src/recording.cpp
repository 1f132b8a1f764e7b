// simulate(): the body model sampled by three IMUs. Each IMU samples at its own instants (offset and clock drift),
// stamped with the common time; sensor errors and the orientation output's errors are applied per sample.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "legcal/sim/simulator.hpp"
#include "orientation_errors.hpp"
#include "sensor_errors.hpp"

namespace legcal::sim {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr double kMaxSamples = 5.0e7;  // ~3.6 GB of rows: beyond this a caller has made a unit mistake

void validate(const SimConfig& c) {
  auto finite_positive = [](double x) { return std::isfinite(x) && x > 0.0; };
  if (!finite_positive(c.rate_hz)) {
    throw std::invalid_argument("rate_hz must be a positive number");
  }
  if (!finite_positive(c.duration_s)) {
    throw std::invalid_argument("duration_s must be a positive number");
  }
  if (!std::isfinite(c.mount_in_plane_max_deg) || c.mount_in_plane_max_deg < 0.0 || c.mount_in_plane_max_deg > 180.0) {
    throw std::invalid_argument("mount_in_plane_max_deg must be in [0, 180]");
  }
  if (c.duration_s * c.rate_hz > kMaxSamples) {
    throw std::invalid_argument("duration_s * rate_hz is too large");
  }
  const NoiseConfig& n = c.noise;
  for (const double x :
       {n.gyr_noise_rad_s, n.acc_noise_mps2, n.gyr_bias_rad_s, n.acc_bias_mps2, n.gyr_scale_err, n.acc_scale_err,
        n.acc_range_mps2, n.gyr_range_rad_s, n.mag_noise_ut, n.ori_tilt_rw_deg_sqrt_s, n.ori_heading_offset_deg,
        n.ori_heading_drift_deg_s, n.mag_disturbance_ut, n.mag_disturbance_heading_deg}) {
    if (!std::isfinite(x) || x < 0.0) {
      throw std::invalid_argument("noise parameters must be finite and >= 0");
    }
  }
  if (!std::isfinite(n.ori_heading_uniform_deg) || n.ori_heading_uniform_deg < 0.0 ||
      n.ori_heading_uniform_deg > 180.0) {
    throw std::invalid_argument("ori_heading_uniform_deg must be in [0, 180]");
  }
  if (n.mag_disturbance_episodes < 0 || n.mag_disturbance_episodes > 100) {
    throw std::invalid_argument("mag_disturbance_episodes must be in [0, 100]");
  }
  if (n.mag_disturbance_episodes > 0 &&
      !(n.mag_disturbance_duration_s > 0.0 && n.mag_disturbance_duration_s <= c.duration_s)) {
    throw std::invalid_argument("mag_disturbance_duration_s must be positive and at most the duration");
  }
  const SamplingConfig& sc = c.sampling;
  if (!std::isfinite(sc.offset_max_s) || sc.offset_max_s < 0.0 || sc.offset_max_s > 1.0) {
    throw std::invalid_argument("the sample-time offset must be in [0, 1] s");
  }
  if (!std::isfinite(sc.drift_max_ppm) || sc.drift_max_ppm < 0.0 || sc.drift_max_ppm > 1e5) {
    throw std::invalid_argument("the clock drift must be in [0, 100000] ppm");
  }
}

// Sample-time offset and drift per IMU (stream kSampling), drawn only when asked for.
std::array<ImuRecordingTruth, io::kImuCount> draw_sampling(const SimConfig& c) {
  std::array<ImuRecordingTruth, io::kImuCount> out{};
  if (c.sampling.offset_max_s > 0.0 || c.sampling.drift_max_ppm > 0.0) {
    Rng rng(c.seed, stream::kSampling);
    for (ImuRecordingTruth& t : out) {
      t.time_offset_s = rng.uniform(-1.0, 1.0) * c.sampling.offset_max_s;
      t.clock_drift_ppm = rng.uniform(-1.0, 1.0) * c.sampling.drift_max_ppm;
    }
  }
  return out;
}

// Running statistics of an IMU's offset from its nominal mounting.
struct MotionStats {
  double max_d = 0.0, sum_d2 = 0.0, max_r = 0.0, sum_r2 = 0.0;
  Vec3 sum = Vec3::Zero();
  Vec3 sum_rot = Vec3::Zero();
  void add(const MountOffset& m) {
    sum_rot += m.rotation_vector_segment_rad;
    const double d = m.displacement_segment_m.norm();
    max_d = std::max(max_d, d);
    sum_d2 += d * d;
    max_r = std::max(max_r, m.rotation_rad);
    sum_r2 += m.rotation_rad * m.rotation_rad;
    sum += m.displacement_segment_m;
  }
};

}  // namespace

SimOutput simulate(const SimConfig& config) {
  validate(config);
  const LowerBodyModel model(config);
  const NoiseConfig& nc = config.noise;
  const auto n_samples = static_cast<std::size_t>(std::floor(config.duration_s * config.rate_hz + 0.5));
  const double dt_s = 1.0 / config.rate_hz;

  Rng rng(config.seed, stream::kNoise);
  detail::OrientationErrors ori(config, dt_s);
  std::array<detail::SensorErrors, io::kImuCount> err;
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    err[s] = detail::draw_sensor_errors(rng, nc);
    ori.set_heading_offset(s, nc.ori_heading_offset_deg * kDegToRad * rng.normal());
  }

  SimOutput out;
  out.truth = model.truth();
  out.truth.mag_disturbances = ori.episodes();
  out.truth.recording = draw_sampling(config);
  ori.fill_truth(&out.truth.recording);
  bool same_instants = true;
  for (const ImuRecordingTruth& r : out.truth.recording) {
    same_instants = same_instants && r.time_offset_s == 0.0 && r.clock_drift_ppm == 0.0;
  }

  io::Recording& rec = out.rec;
  rec.has_imu = {true, true, true};
  rec.has_mag = {config.with_mag, config.with_mag, config.with_mag};
  rec.has_quat = {config.with_orientation, config.with_orientation, config.with_orientation};
  const Motion motion = config.resolved_motion();
  const std::string what = is_paper_type(motion) ? "type " + std::to_string(config.motion_type) : to_string(motion);
  const std::string knee = model.truth().knee_hinge                     ? ", hinge knee"
                           : model.truth().knee_off_axis_fraction > 0.0 ? ", knee coupled off its hinge axis"
                                                                        : ", 3-DOF knee";
  // The comment keeps the name the files had when their bytes were fixed (SimGolden.*), not the tool's.
  rec.comments.push_back(" legcal simulate: " + what + ", seed " + std::to_string(config.seed) + knee);
  rec.t_s.reserve(n_samples);
  rec.rows.reserve(n_samples);
  std::array<Eigen::Quaterniond, io::kImuCount> prev_q;
  std::array<MotionStats, io::kImuCount> stats;
  BodyState common;
  for (std::size_t i = 0; i < n_samples; ++i) {
    const double t_s = static_cast<double>(i) * dt_s;
    if (same_instants) {
      common = model.evaluate(t_s);
    }
    std::array<io::ImuRow, io::kImuCount> row;
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      const ImuRecordingTruth& clock = out.truth.recording[s];
      const double t_imu_s = same_instants ? t_s : t_s + clock.time_offset_s + clock.clock_drift_ppm * 1e-6 * t_s;
      BodyState own;
      if (!same_instants) {
        own = model.evaluate(t_imu_s);
      }
      const BodyState& st = same_instants ? common : own;
      const ImuKinematics& k = st.imu[s];
      stats[s].add(st.mount_offset[s]);
      const detail::SensorErrors& e = err[s];
      // Every noise draw happens whatever the configuration, so the stream position never depends on it.
      const Vec3 gyr_n = detail::draw3(rng, nc.gyr_noise_rad_s);
      const Vec3 acc_n = detail::draw3(rng, nc.acc_noise_mps2);
      const Vec3 mag_n = detail::draw3(rng, nc.mag_noise_ut);
      const double tilt_n1 = ori.tilt_step_rad() * rng.normal();
      const double tilt_n2 = ori.tilt_step_rad() * rng.normal();
      const Vec3 gyr = k.omega_rad_s.cwiseProduct(Vec3::Ones() + e.gyr_scale) + e.gyr_bias + gyr_n;
      const Vec3 acc = k.specific_force_mps2().cwiseProduct(Vec3::Ones() + e.acc_scale) + e.acc_bias + acc_n;
      Vec3 field_dist_G_ut;
      const double heading_dist_rad = ori.disturbance(s, t_imu_s, &field_dist_G_ut);
      const Vec3 mag = k.R_GS.transpose() * (kEarthField_ut + field_dist_G_ut) + mag_n;
      for (int a = 0; a < 3; ++a) {
        const auto ua = static_cast<std::size_t>(a);
        row[s].gyr_rad_s[ua] = detail::saturate(gyr[a], nc.gyr_range_rad_s);
        row[s].acc_mps2[ua] = detail::saturate(acc[a], nc.acc_range_mps2);
        row[s].mag_ut[ua] = config.with_mag ? mag[a] : 0.0;
      }
      if (i > 0) {
        ori.step_tilt(s, tilt_n1, tilt_n2);  // the error starts at zero: the filter was aligned at start-up
      }
      if (config.with_orientation) {
        Eigen::Quaterniond q = ori.output(s, t_imu_s, heading_dist_rad, k.R_GS);
        // Keep the quaternion sign continuous in time: consumers may interpolate.
        if ((i == 0 && q.w() < 0.0) || (i > 0 && q.dot(prev_q[s]) < 0.0)) {
          q.coeffs() = -q.coeffs();
        }
        prev_q[s] = q;
        row[s].quat_wxyz = {q.w(), q.x(), q.y(), q.z()};
      }
    }
    rec.t_s.push_back(t_s);
    rec.rows.push_back(row);
  }
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    ImuRecordingTruth& r = out.truth.recording[s];
    const double n = std::max<double>(1.0, static_cast<double>(n_samples));
    r.max_displacement_m = stats[s].max_d;
    r.rms_displacement_m = std::sqrt(stats[s].sum_d2 / n);
    r.max_rotation_deg = stats[s].max_r / kDegToRad;
    r.rms_rotation_deg = std::sqrt(stats[s].sum_r2 / n) / kDegToRad;
    const Vec3 mean = stats[s].sum / n;
    r.mean_displacement_segment_m = {mean.x(), mean.y(), mean.z()};
    const Vec3 mean_rot = stats[s].sum_rot / n;
    r.mean_rotation_segment_rad = {mean_rot.x(), mean_rot.y(), mean_rot.z()};
  }
  return out;
}

}  // namespace legcal::sim
