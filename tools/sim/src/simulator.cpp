#include "legcal/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <utility>

namespace legcal::sim {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kPelvisHeight_m = 0.95;
constexpr double kMainRamp_s = 1.0;       // fade-in of the main motion after the isolation phase
constexpr double kIsolationLead_s = 0.5;  // standstill before the first isolated DOF
constexpr double kIsolationLen_s = 2.5;
constexpr double kIsolationGap_s = 0.25;
constexpr double kIsolationFreq_hz = 1.0;
constexpr double kMaxSamples = 5.0e7;  // ~3.6 GB of rows: beyond this a caller has made a unit mistake

// Value and first two time derivatives of a scalar: forward-mode differentiation, so angles, rates and
// accelerations come from one expression and cannot drift apart.
struct Jet {
  double v = 0.0;
  double d = 0.0;
  double dd = 0.0;
};
Jet operator+(Jet a, Jet b) {
  return {a.v + b.v, a.d + b.d, a.dd + b.dd};
}
Jet operator*(Jet a, Jet b) {
  return {a.v * b.v, a.d * b.v + a.v * b.d, a.dd * b.v + 2.0 * a.d * b.d + a.v * b.dd};
}
Jet operator*(double k, Jet a) {
  return {k * a.v, k * a.d, k * a.dd};
}
Jet jet_sin(Jet a) {
  const double s = std::sin(a.v);
  const double c = std::cos(a.v);
  return {s, c * a.d, c * a.dd - s * a.d * a.d};
}
Jet linear_in_time(double t_s, double rate, double offset) {
  return {rate * t_s + offset, rate, 0.0};
}

// Quintic smootherstep: continuous up to the second derivative, so the window adds no jump in alpha or jerk-free
// steps in acceleration that a numerical check would trip over.
Jet smootherstep(double t_s, double t0_s, double len_s) {
  if (t_s <= t0_s) {
    return {};
  }
  if (t_s >= t0_s + len_s) {
    return {1.0, 0.0, 0.0};
  }
  const double x = (t_s - t0_s) / len_s;
  const double x2 = x * x;
  return {x2 * x * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - 2.0 * x + x2) / len_s,
          60.0 * x * (1.0 - 3.0 * x + 2.0 * x2) / (len_s * len_s)};
}

struct Sine {
  double amp = 0.0;
  double freq_hz = 0.0;
  double phase_rad = 0.0;
  [[nodiscard]] Jet at(double t_s) const {
    const double w = 2.0 * kPi * freq_hz;
    const double x = w * t_s + phase_rad;
    return {amp * std::sin(x), amp * w * std::cos(x), -amp * w * w * std::sin(x)};
  }
};

struct Dof {
  double offset = 0.0;
  std::vector<Sine> sines;
  double iso_amp = 0.0;
  double iso_t0_s = -1.0;  // < 0: not isolated

  [[nodiscard]] Jet at(double t_s, double main_t0_s) const {
    Jet main;
    for (const Sine& s : sines) {
      main = main + s.at(t_s);
    }
    const Jet window = main_t0_s > 0.0 ? smootherstep(t_s, main_t0_s, kMainRamp_s) : Jet{1.0, 0.0, 0.0};
    Jet out = Jet{offset, 0.0, 0.0} + window * main;
    if (iso_t0_s >= 0.0 && t_s > iso_t0_s && t_s < iso_t0_s + kIsolationLen_s) {
      // sin^3 envelope: zero with zero first and second derivative at both ends.
      const double tau = t_s - iso_t0_s;
      const Jet env = jet_sin(linear_in_time(tau, kPi / kIsolationLen_s, 0.0));
      const Jet osc = jet_sin(linear_in_time(tau, 2.0 * kPi * kIsolationFreq_hz, 0.0));
      out = out + iso_amp * (env * env * env * osc);
    }
    return out;
  }
};

enum DofIndex : std::size_t {
  kPelX,
  kPelY,
  kPelZ,
  kPelRoll,
  kPelPitch,
  kPelYaw,
  kHipFlex,
  kHipAbd,
  kHipRot,
  kKneeFlex,
  kKneeAbd,
  kKneeRot,
  kDofCount
};

// Rotation with body-frame angular velocity and acceleration.
struct RotState {
  Mat3 R = Mat3::Identity();
  Vec3 w = Vec3::Zero();
  Vec3 a = Vec3::Zero();
};

// Rotation by angle th about an axis u fixed in both parent and child: rate and acceleration lie along u.
RotState elementary(const Vec3& u, Jet th) {
  return {Eigen::AngleAxisd(th.v, u).toRotationMatrix(), u * th.d, u * th.dd};
}

// R_GC = R_GP R_PC. w_C = R_PC^T w_P + w_PC; differentiating with dR_PC^T/dt = -[w_PC]x R_PC^T gives alpha.
RotState compose(const RotState& p, const RotState& c) {
  const Vec3 wp = c.R.transpose() * p.w;
  return {p.R * c.R, wp + c.w, c.R.transpose() * p.a + c.a + wp.cross(c.w)};
}

struct SegState {
  RotState rot;
  Vec3 p = Vec3::Zero();
  Vec3 v = Vec3::Zero();
  Vec3 a = Vec3::Zero();
};

// Kinematics of the point fixed at r (segment frame): rigid-body transport of velocity and acceleration.
SegState point_of(const SegState& s, const Vec3& r) {
  SegState out = s;
  out.p = s.p + s.rot.R * r;
  out.v = s.v + s.rot.R * s.rot.w.cross(r);
  out.a = s.a + s.rot.R * (s.rot.a.cross(r) + s.rot.w.cross(s.rot.w.cross(r)));
  return out;
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27U)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31U);
}

// Own uniform/normal on top of mt19937_64: std:: distributions differ between standard libraries, and the same
// seed must give the same bytes everywhere.
class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t stream) : eng_(splitmix64(seed ^ splitmix64(stream))) {}
  double uniform() { return static_cast<double>(eng_() >> 11U) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double sign() { return uniform() < 0.5 ? -1.0 : 1.0; }
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]: log stays finite
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::mt19937_64 eng_;
};

// Independent streams: changing the motion type or the noise keeps the same geometry for the same seed, which
// makes paired comparisons (type 1 vs type 2, with vs without noise) meaningful.
constexpr std::uint64_t kGeometryStream = 1;
constexpr std::uint64_t kMotionStream = 2;
constexpr std::uint64_t kNoiseStream = 3;
// A stream of its own, so that adding episodes leaves every other draw (and the bytes without episodes) unchanged.
constexpr std::uint64_t kDisturbanceStream = 4;

std::array<double, 3> to_array(const Vec3& v) {
  return {v.x(), v.y(), v.z()};
}
Vec3 to_vec(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}

std::vector<Sine> random_sines(Rng& rng, double total_amp, int count) {
  std::vector<double> weights(static_cast<std::size_t>(count));
  double sum = 0.0;
  for (double& w : weights) {
    w = rng.uniform(0.3, 1.0);
    sum += w;
  }
  std::vector<Sine> out;
  for (const double w : weights) {
    out.push_back({total_amp * w / sum, rng.uniform(0.3, 2.0), rng.uniform(0.0, 2.0 * kPi)});
  }
  return out;
}

}  // namespace

Vec3 ImuKinematics::specific_force_mps2() const {
  return R_GS.transpose() * (a_mps2 - Vec3(0.0, 0.0, -kGravity_mps2));
}

NoiseConfig consumer_mems(double rate_hz) {
  // InvenSense ICM-20948 datasheet (DS-000189): gyro rate noise density 0.015 dps/sqrt(Hz), accelerometer noise
  // density 230 ug/sqrt(Hz), gyro sensitivity tolerance +-1.5 %, accelerometer +-0.5 %, ranges +-2000 dps and
  // +-16 g. Per-sample std assumes the digital low-pass passes up to Nyquist (noise bandwidth rate/2).
  const double bw_hz = 0.5 * rate_hz;
  NoiseConfig n;
  n.gyr_noise_rad_s = 0.015 * kDegToRad * std::sqrt(bw_hz);
  n.acc_noise_mps2 = 230e-6 * 9.80665 * std::sqrt(bw_hz);
  // Datasheet zero-rate offset is +-5 dps initial; a product estimates it at standstill, so what remains is the
  // drift since then (~0.2 dps). Accelerometer offset: a few mg after the datasheet's +-50 mg is calibrated out.
  n.gyr_bias_rad_s = 0.2 * kDegToRad;
  n.acc_bias_mps2 = 0.05;
  n.gyr_scale_err = 0.015 / 2.0;  // tolerance taken as 2 sigma
  n.acc_scale_err = 0.005 / 2.0;
  n.acc_range_mps2 = 16.0 * 9.80665;
  n.gyr_range_rad_s = 2000.0 * kDegToRad;
  n.mag_noise_ut = 0.4;  // AK09916 (inside ICM-20948): 0.15 uT/LSB, a few LSB of noise
  // Orientation error scenario of issue 3: about 1 degree of tilt drift per minute, 2 degree heading offset.
  n.ori_tilt_rw_deg_sqrt_s = 1.0 / std::sqrt(60.0);
  n.ori_heading_offset_deg = 2.0;
  return n;
}

struct LowerBodyModel::Impl {
  SimConfig config;
  bool hinge = true;
  Vec3 hip_P = Vec3::Zero();   // hip centre in the pelvis frame
  Vec3 knee_T = Vec3::Zero();  // knee centre in the thigh frame (thigh origin = hip centre)
  Vec3 knee_axis_T = Vec3::UnitY();
  std::array<Vec3, io::kImuCount> r_imu;  // IMU origin in its segment frame
  std::array<Mat3, io::kImuCount> mount;  // R_segment_IMU
  std::array<Dof, kDofCount> dofs;
  double main_t0_s = 0.0;
  Truth truth;

  void draw_geometry();
  void draw_motion();
  void fill_truth();
  [[nodiscard]] BodyState evaluate(double t_s) const;
};

void LowerBodyModel::Impl::draw_geometry() {
  Rng rng(config.seed, kGeometryStream);
  hip_P = Vec3(rng.uniform(-0.02, 0.0), rng.uniform(0.08, 0.10), rng.uniform(-0.10, -0.07));
  const double thigh_m = rng.uniform(0.38, 0.44);
  knee_T = Vec3(0.0, 0.0, -thigh_m);
  // Anatomical knee axis: a few degrees off the hip flexion axis, in both the frontal and transverse planes.
  const double tilt_x = rng.sign() * rng.uniform(2.0, 6.0) * kDegToRad;
  const double tilt_z = rng.sign() * rng.uniform(1.0, 4.0) * kDegToRad;
  knee_axis_T = (Eigen::AngleAxisd(tilt_x, Vec3::UnitX()) * Eigen::AngleAxisd(tilt_z, Vec3::UnitZ()) * Vec3::UnitY())
                    .normalized();

  // IMU sites on the skin. A: posterolateral pelvis (ellipse of half-axes 10 cm x 14 cm around the pelvis
  // origin); B: front-to-lateral mid-thigh; C: lateral shank. Outward normals give the mounting plane.
  std::array<Vec3, io::kImuCount> normal;
  const double beta = rng.uniform(0.0, 60.0) * kDegToRad;
  r_imu[0] = Vec3(-0.10 * std::cos(beta), 0.14 * std::sin(beta), rng.uniform(-0.02, 0.05));
  normal[0] = Vec3(-std::cos(beta) / 0.10, std::sin(beta) / 0.14, 0.0).normalized();
  const double gamma_b = rng.uniform(20.0, 90.0) * kDegToRad;
  const double radius_b = rng.uniform(0.07, 0.09);
  r_imu[1] = Vec3(radius_b * std::cos(gamma_b), radius_b * std::sin(gamma_b), rng.uniform(-0.24, -0.16));
  normal[1] = Vec3(std::cos(gamma_b), std::sin(gamma_b), 0.0);
  const double gamma_c = rng.uniform(60.0, 120.0) * kDegToRad;
  const double radius_c = rng.uniform(0.045, 0.06);
  r_imu[2] = Vec3(radius_c * std::cos(gamma_c), radius_c * std::sin(gamma_c), rng.uniform(-0.18, -0.08));
  normal[2] = Vec3(std::cos(gamma_c), std::sin(gamma_c), 0.0);

  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    // Drawn even when unused so that random_mounting does not shift the rest of the stream.
    const double in_plane = rng.uniform(-1.0, 1.0) * config.mount_in_plane_max_deg * kDegToRad;
    const double tilt = rng.uniform(0.0, 10.0) * kDegToRad;
    const double tilt_dir = rng.uniform(0.0, 2.0 * kPi);
    if (!config.random_mounting) {
      mount[s] = Mat3::Identity();
      continue;
    }
    // IMU z = skin normal, x = up the segment; then an in-plane angle (the pocket fixes it only roughly) and a
    // small tilt for the uneven skin surface.
    Mat3 base;
    base.col(2) = normal[s];
    base.col(0) = Vec3::UnitZ();
    base.col(1) = normal[s].cross(Vec3::UnitZ());
    const Vec3 tilt_axis = std::cos(tilt_dir) * base.col(0) + std::sin(tilt_dir) * base.col(1);
    mount[s] = Eigen::AngleAxisd(tilt, tilt_axis).toRotationMatrix() * base *
               Eigen::AngleAxisd(in_plane, Vec3::UnitZ()).toRotationMatrix();
  }
  if (config.l_mA) {
    r_imu[0] = hip_P + mount[0] * to_vec(*config.l_mA);
  }
  if (config.l_mB) {
    r_imu[1] = mount[1] * to_vec(*config.l_mB);
  }
}

void LowerBodyModel::Impl::draw_motion() {
  Rng rng(config.seed, kMotionStream);
  dofs[kKneeFlex].offset = 0.5;  // rest pose slightly flexed: the knee never hyperextends below zero

  // Amplitudes: metres for the pelvis translation, radians otherwise.
  std::array<double, kDofCount> amp{};
  if (config.motion_type == 1) {
    // Natural calibration movement: one swing rhythm drives every DOF (low variation among DOFs), the pelvis
    // follows the swing partly in phase, small independent parts keep it from being exactly degenerate.
    amp = {0.03, 0.015, 0.01, 0.06, 0.08, 0.18, 0.30, 0.08, 0.12, 0.42, 0.04, 0.05};
    const double f0_hz = rng.uniform(0.7, 1.0);
    const double phase0 = rng.uniform(0.0, 2.0 * kPi);
    std::array<double, kDofCount> lag{};
    for (double& l : lag) {
      l = rng.uniform(-0.4, 0.4);
    }
    lag[kKneeFlex] -= 1.2;        // the knee flexes after the hip
    lag[kPelPitch] += 0.5 * kPi;  // the pelvis tilts at the ends of the swing, not with it
    lag[kHipRot] += kPi;          // the thigh counter-rotates against the pelvis yaw and keeps facing forward
    for (std::size_t j = 0; j < kDofCount; ++j) {
      const double f_hz = j == kPelZ ? 2.0 * f0_hz : f0_hz;  // the pelvis bobs twice per swing
      dofs[j].sines.push_back({amp[j], f_hz, phase0 + lag[j]});
      dofs[j].sines.push_back({0.15 * amp[j], rng.uniform(0.3, 2.0), rng.uniform(0.0, 2.0 * kPi)});
    }
  } else {
    // Types 0 and 2: every DOF a sum of three sinusoids with its own frequencies and phases.
    amp = config.motion_type == 2
              ? std::array<double, kDofCount>{0.05, 0.04, 0.03, 0.3, 0.1, 0.7, 0.65, 0.4, 0.25, 0.45, 0.3, 0.4}
              : std::array<double, kDofCount>{0.05, 0.04, 0.03, 0.15, 0.15, 0.2, 0.6, 0.3, 0.35, 0.45, 0.15, 0.25};
    for (std::size_t j = 0; j < kDofCount; ++j) {
      dofs[j].sines = random_sines(rng, amp[j], 3);
    }
  }
  if (hinge) {
    dofs[kKneeAbd].sines.clear();
    dofs[kKneeRot].sines.clear();
  }

  const bool isolation = config.axis_isolation.value_or(config.motion_type != 0);
  truth.isolation.clear();
  main_t0_s = 0.0;
  if (isolation) {
    const std::array<std::pair<DofIndex, double>, 6> plan = {
        {{kHipFlex, 0.5}, {kHipAbd, 0.25}, {kHipRot, 0.3}, {kKneeFlex, 0.45}, {kKneeAbd, 0.12}, {kKneeRot, 0.2}}};
    const std::array<const char*, kDofCount> names = {
        "", "", "", "", "", "", "hip_flex", "hip_abd", "hip_rot", "knee_flex", "knee_abd", "knee_rot"};
    double t_s = kIsolationLead_s;
    for (const auto& [dof, iso_amp] : plan) {
      if (hinge && (dof == kKneeAbd || dof == kKneeRot)) {
        continue;
      }
      dofs[dof].iso_amp = iso_amp;
      dofs[dof].iso_t0_s = t_s;
      truth.isolation.push_back({names[dof], t_s, t_s + kIsolationLen_s});
      t_s += kIsolationLen_s + kIsolationGap_s;
    }
    main_t0_s = t_s;
  }
  truth.main_motion_start_s = main_t0_s;
}

void LowerBodyModel::Impl::fill_truth() {
  const Vec3 l_mA = mount[0].transpose() * (r_imu[0] - hip_P);
  const Vec3 l_mB = mount[1].transpose() * r_imu[1];
  const Vec3 l_nB = mount[1].transpose() * (r_imu[1] - knee_T);
  const Vec3 l_nC = mount[2].transpose() * r_imu[2];  // shank origin = knee centre
  // The shank frame equals the thigh frame at zero knee angles, so the knee axis has the same segment
  // coordinates in both.
  const Vec3 axis_B = mount[1].transpose() * knee_axis_T;
  const Vec3 axis_C = mount[2].transpose() * knee_axis_T;
  const double s = hinge ? 0.5 * (axis_B.dot(l_nB) + axis_C.dot(l_nC)) : 0.0;
  truth.l_mA = to_array(l_mA);
  truth.l_mB = to_array(l_mB);
  truth.l_nB_anatomical = to_array(l_nB);
  truth.l_nC_anatomical = to_array(l_nC);
  truth.l_nB = to_array(l_nB - s * axis_B);
  truth.l_nC = to_array(l_nC - s * axis_C);
  truth.hinge_shift_m = s;
  truth.knee_hinge = hinge;
  truth.hip_axis_B = to_array(mount[1].transpose() * Vec3::UnitY());
  truth.knee_axis_B = to_array(axis_B);
  truth.knee_axis_C = to_array(axis_C);
  truth.thigh_length_m = -knee_T.z();
  truth.knee_axis_tilt_deg = std::acos(std::clamp(knee_axis_T.dot(Vec3::UnitY()), -1.0, 1.0)) / kDegToRad;
  truth.hip_centre_pelvis_m = to_array(hip_P);
  for (std::size_t k = 0; k < io::kImuCount; ++k) {
    truth.imu_pos_segment_m[k] = to_array(r_imu[k]);
    Eigen::Quaterniond q(mount[k]);
    if (q.w() < 0.0) {
      q.coeffs() = -q.coeffs();
    }
    truth.mount_quat_wxyz[k] = {q.w(), q.x(), q.y(), q.z()};
  }
}

BodyState LowerBodyModel::Impl::evaluate(double t_s) const {
  std::array<Jet, kDofCount> q;
  for (std::size_t j = 0; j < kDofCount; ++j) {
    q[j] = dofs[j].at(t_s, main_t0_s);
  }

  SegState pelvis;
  pelvis.rot = compose(compose(elementary(Vec3::UnitZ(), q[kPelYaw]), elementary(Vec3::UnitY(), q[kPelPitch])),
                       elementary(Vec3::UnitX(), q[kPelRoll]));
  pelvis.p = Vec3(q[kPelX].v, q[kPelY].v, kPelvisHeight_m + q[kPelZ].v);
  pelvis.v = Vec3(q[kPelX].d, q[kPelY].d, q[kPelZ].d);
  pelvis.a = Vec3(q[kPelX].dd, q[kPelY].dd, q[kPelZ].dd);

  // Flexion is the distal-most rotation so that its axis is fixed in the thigh (and the knee's in the shank):
  // that is the axis an isolated flexion movement reveals.
  const RotState hip = compose(compose(elementary(Vec3::UnitX(), q[kHipAbd]), elementary(Vec3::UnitZ(), q[kHipRot])),
                               elementary(Vec3::UnitY(), q[kHipFlex]));
  SegState thigh = point_of(pelvis, hip_P);
  thigh.rot = compose(pelvis.rot, hip);

  const RotState knee_flex = elementary(knee_axis_T, q[kKneeFlex]);
  const RotState knee =
      hinge
          ? knee_flex
          : compose(compose(elementary(Vec3::UnitX(), q[kKneeAbd]), elementary(Vec3::UnitZ(), q[kKneeRot])), knee_flex);
  SegState shank = point_of(thigh, knee_T);
  shank.rot = compose(thigh.rot, knee);

  BodyState out;
  out.hip_centre_G_m = thigh.p;
  out.knee_centre_G_m = shank.p;
  const std::array<const SegState*, io::kImuCount> segs = {&pelvis, &thigh, &shank};
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    const SegState pt = point_of(*segs[s], r_imu[s]);
    ImuKinematics& k = out.imu[s];
    k.R_GS = pt.rot.R * mount[s];
    k.omega_rad_s = mount[s].transpose() * pt.rot.w;
    k.alpha_rad_s2 = mount[s].transpose() * pt.rot.a;
    k.p_m = pt.p;
    k.v_mps = pt.v;
    k.a_mps2 = pt.a;
  }
  return out;
}

LowerBodyModel::LowerBodyModel(const SimConfig& config) : impl_(std::make_unique<Impl>()) {
  if (config.motion_type < 0 || config.motion_type > 2) {
    throw std::invalid_argument("motion_type must be 0, 1 or 2");
  }
  impl_->config = config;
  impl_->hinge = config.motion_type != 2 && config.knee_hinge;
  impl_->draw_geometry();
  impl_->draw_motion();
  impl_->fill_truth();
}
LowerBodyModel::~LowerBodyModel() = default;
LowerBodyModel::LowerBodyModel(LowerBodyModel&&) noexcept = default;
LowerBodyModel& LowerBodyModel::operator=(LowerBodyModel&&) noexcept = default;
BodyState LowerBodyModel::evaluate(double t_s) const {
  return impl_->evaluate(t_s);
}
const Truth& LowerBodyModel::truth() const {
  return impl_->truth;
}

namespace {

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
  for (const double x : {n.gyr_noise_rad_s, n.acc_noise_mps2, n.gyr_bias_rad_s, n.acc_bias_mps2, n.gyr_scale_err,
                         n.acc_scale_err, n.acc_range_mps2, n.gyr_range_rad_s, n.mag_noise_ut, n.ori_tilt_rw_deg_sqrt_s,
                         n.ori_heading_offset_deg, n.mag_disturbance_ut, n.mag_disturbance_heading_deg}) {
    if (!std::isfinite(x) || x < 0.0) {
      throw std::invalid_argument("noise parameters must be finite and >= 0");
    }
  }
  if (n.mag_disturbance_episodes < 0 || n.mag_disturbance_episodes > 100) {
    throw std::invalid_argument("mag_disturbance_episodes must be in [0, 100]");
  }
  if (n.mag_disturbance_episodes > 0 &&
      !(n.mag_disturbance_duration_s > 0.0 && n.mag_disturbance_duration_s <= c.duration_s)) {
    throw std::invalid_argument("mag_disturbance_duration_s must be positive and at most the duration");
  }
}

double saturate(double x, double range) {
  return range > 0.0 ? std::clamp(x, -range, range) : x;
}

}  // namespace

SimOutput simulate(const SimConfig& config) {
  validate(config);
  const LowerBodyModel model(config);
  const NoiseConfig& nc = config.noise;
  const auto n_samples = static_cast<std::size_t>(std::floor(config.duration_s * config.rate_hz + 0.5));
  const double dt_s = 1.0 / config.rate_hz;

  Rng rng(config.seed, kNoiseStream);
  struct ImuErrors {
    Vec3 gyr_bias, acc_bias, gyr_scale, acc_scale;
    double heading_rad = 0.0;
    Eigen::Vector2d tilt_rad = Eigen::Vector2d::Zero();
  };
  std::array<ImuErrors, io::kImuCount> err;
  auto draw3 = [&rng](double sigma) { return Vec3(sigma * rng.normal(), sigma * rng.normal(), sigma * rng.normal()); };
  for (ImuErrors& e : err) {
    e.gyr_bias = draw3(nc.gyr_bias_rad_s);
    e.acc_bias = draw3(nc.acc_bias_mps2);
    e.gyr_scale = draw3(nc.gyr_scale_err);
    e.acc_scale = draw3(nc.acc_scale_err);
    e.heading_rad = nc.ori_heading_offset_deg * kDegToRad * rng.normal();
  }
  const double tilt_step_rad = nc.ori_tilt_rw_deg_sqrt_s * kDegToRad * std::sqrt(dt_s);

  SimOutput out;
  out.truth = model.truth();
  {
    Rng drng(config.seed, kDisturbanceStream);
    const double span_s = std::max(0.0, config.duration_s - nc.mag_disturbance_duration_s);
    for (int s = 0; s < static_cast<int>(io::kImuCount); ++s) {
      for (int k = 0; k < nc.mag_disturbance_episodes; ++k) {
        MagDisturbance d;
        d.imu = s;
        d.t0_s = drng.uniform() * span_s;
        d.t1_s = d.t0_s + nc.mag_disturbance_duration_s;
        Vec3 dir(drng.normal(), drng.normal(), drng.normal());
        dir = dir.norm() > 0.0 ? Vec3(dir.normalized()) : Vec3::UnitX();
        d.field_G_ut = to_array(nc.mag_disturbance_ut * dir);
        d.heading_peak_deg = (drng.uniform() < 0.5 ? -1.0 : 1.0) * nc.mag_disturbance_heading_deg;
        out.truth.mag_disturbances.push_back(d);
      }
    }
  }
  // Field and heading error of the episodes at time t for IMU s.
  auto disturbance = [&out](std::size_t s, double t_s, Vec3* field_G_ut) {
    constexpr double kDecay_s = 10.0;
    double heading_deg = 0.0;
    *field_G_ut = Vec3::Zero();
    for (const MagDisturbance& d : out.truth.mag_disturbances) {
      if (static_cast<std::size_t>(d.imu) != s || t_s < d.t0_s) {
        continue;
      }
      if (t_s < d.t1_s) {
        *field_G_ut += Vec3(d.field_G_ut[0], d.field_G_ut[1], d.field_G_ut[2]);
        heading_deg += d.heading_peak_deg * (t_s - d.t0_s) / (d.t1_s - d.t0_s);
      } else {
        heading_deg += d.heading_peak_deg * std::exp(-(t_s - d.t1_s) / kDecay_s);
      }
    }
    return heading_deg * kDegToRad;
  };
  io::Recording& rec = out.rec;
  rec.has_imu = {true, true, true};
  rec.has_mag = {config.with_mag, config.with_mag, config.with_mag};
  rec.has_quat = {config.with_orientation, config.with_orientation, config.with_orientation};
  rec.comments.push_back(" legcal simulate: type " + std::to_string(config.motion_type) + ", seed " +
                         std::to_string(config.seed) + (model.truth().knee_hinge ? ", hinge knee" : ", 3-DOF knee"));
  rec.t_s.reserve(n_samples);
  rec.rows.reserve(n_samples);
  std::array<Eigen::Quaterniond, io::kImuCount> prev_q;
  for (std::size_t i = 0; i < n_samples; ++i) {
    const double t_s = static_cast<double>(i) * dt_s;
    const BodyState st = model.evaluate(t_s);
    std::array<io::ImuRow, io::kImuCount> row;
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      const ImuKinematics& k = st.imu[s];
      ImuErrors& e = err[s];
      // Every noise draw happens whatever the configuration, so the stream position never depends on it.
      const Vec3 gyr_n = draw3(nc.gyr_noise_rad_s);
      const Vec3 acc_n = draw3(nc.acc_noise_mps2);
      const Vec3 mag_n = draw3(nc.mag_noise_ut);
      const Eigen::Vector2d tilt_n(tilt_step_rad * rng.normal(), tilt_step_rad * rng.normal());
      const Vec3 gyr = k.omega_rad_s.cwiseProduct(Vec3::Ones() + e.gyr_scale) + e.gyr_bias + gyr_n;
      const Vec3 acc = k.specific_force_mps2().cwiseProduct(Vec3::Ones() + e.acc_scale) + e.acc_bias + acc_n;
      Vec3 field_dist_G_ut;
      const double heading_dist_rad = disturbance(s, t_s, &field_dist_G_ut);
      const Vec3 mag = k.R_GS.transpose() * (kEarthField_ut + field_dist_G_ut) + mag_n;
      for (int a = 0; a < 3; ++a) {
        const auto ua = static_cast<std::size_t>(a);
        row[s].gyr_rad_s[ua] = saturate(gyr[a], nc.gyr_range_rad_s);
        row[s].acc_mps2[ua] = saturate(acc[a], nc.acc_range_mps2);
        row[s].mag_ut[ua] = config.with_mag ? mag[a] : 0.0;
      }
      if (i > 0) {
        e.tilt_rad += tilt_n;  // the error starts at zero: the filter was aligned at start-up
      }
      if (config.with_orientation) {
        // Errors act in G: tilt about horizontal axes, heading about the vertical.
        const Vec3 tilt_vec(e.tilt_rad.x(), e.tilt_rad.y(), 0.0);
        const double tilt_angle = tilt_vec.norm();
        Mat3 r_err = Eigen::AngleAxisd(e.heading_rad + heading_dist_rad, Vec3::UnitZ()).toRotationMatrix();
        if (tilt_angle > 0.0) {
          r_err = r_err * Eigen::AngleAxisd(tilt_angle, tilt_vec / tilt_angle).toRotationMatrix();
        }
        Eigen::Quaterniond q(r_err * k.R_GS);
        q.normalize();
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
  return out;
}

nlohmann::json truth_to_json(const Truth& truth, const SimConfig& config) {
  nlohmann::json j;
  j["l_mA"] = truth.l_mA;
  j["l_mB"] = truth.l_mB;
  j["l_nB"] = truth.l_nB;
  j["l_nC"] = truth.l_nC;
  j["l_nB_anatomical"] = truth.l_nB_anatomical;
  j["l_nC_anatomical"] = truth.l_nC_anatomical;
  j["hip_axis_B"] = truth.hip_axis_B;
  j["knee_axis_B"] = truth.knee_axis_B;
  j["knee_axis_C"] = truth.knee_axis_C;
  j["knee_hinge"] = truth.knee_hinge;
  j["hinge_shift_m"] = truth.hinge_shift_m;
  j["knee_convention"] = truth.knee_hinge ? "seel_closest_point" : "anatomical";
  j["thigh_length_m"] = truth.thigh_length_m;
  j["knee_axis_tilt_deg"] = truth.knee_axis_tilt_deg;
  j["hip_centre_pelvis_m"] = truth.hip_centre_pelvis_m;
  nlohmann::json imus = nlohmann::json::object();
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    imus[std::string(1, io::kImuLetters[s])] = {{"pos_segment_m", truth.imu_pos_segment_m[s]},
                                                {"mount_quat_wxyz", truth.mount_quat_wxyz[s]}};
  }
  j["imus"] = imus;
  j["main_motion_start_s"] = truth.main_motion_start_s;
  nlohmann::json iso = nlohmann::json::array();
  for (const IsolationWindow& w : truth.isolation) {
    iso.push_back({{"dof", w.dof}, {"t0_s", w.t0_s}, {"t1_s", w.t1_s}});
  }
  j["isolation"] = iso;
  nlohmann::json md = nlohmann::json::array();
  for (const MagDisturbance& d : truth.mag_disturbances) {
    md.push_back({{"imu", std::string(1, io::kImuLetters[static_cast<std::size_t>(d.imu)])},
                  {"t0_s", d.t0_s},
                  {"t1_s", d.t1_s},
                  {"field_G_ut", d.field_G_ut},
                  {"heading_peak_deg", d.heading_peak_deg}});
  }
  j["mag_disturbances"] = md;

  const NoiseConfig& n = config.noise;
  nlohmann::json c;
  c["motion_type"] = config.motion_type;
  c["seed"] = config.seed;
  c["duration_s"] = config.duration_s;
  c["rate_hz"] = config.rate_hz;
  c["knee_hinge"] = config.knee_hinge;
  c["random_mounting"] = config.random_mounting;
  c["mount_in_plane_max_deg"] = config.mount_in_plane_max_deg;
  c["axis_isolation"] = config.axis_isolation.value_or(config.motion_type != 0);
  c["with_orientation"] = config.with_orientation;
  c["with_mag"] = config.with_mag;
  c["forced_l_mA"] = config.l_mA ? nlohmann::json(*config.l_mA) : nlohmann::json(nullptr);
  c["forced_l_mB"] = config.l_mB ? nlohmann::json(*config.l_mB) : nlohmann::json(nullptr);
  c["noise"] = {{"gyr_noise_rad_s", n.gyr_noise_rad_s},
                {"acc_noise_mps2", n.acc_noise_mps2},
                {"gyr_bias_rad_s", n.gyr_bias_rad_s},
                {"acc_bias_mps2", n.acc_bias_mps2},
                {"gyr_scale_err", n.gyr_scale_err},
                {"acc_scale_err", n.acc_scale_err},
                {"acc_range_mps2", n.acc_range_mps2},
                {"gyr_range_rad_s", n.gyr_range_rad_s},
                {"mag_noise_ut", n.mag_noise_ut},
                {"ori_tilt_rw_deg_sqrt_s", n.ori_tilt_rw_deg_sqrt_s},
                {"ori_heading_offset_deg", n.ori_heading_offset_deg},
                {"mag_disturbance_episodes", n.mag_disturbance_episodes},
                {"mag_disturbance_duration_s", n.mag_disturbance_duration_s},
                {"mag_disturbance_ut", n.mag_disturbance_ut},
                {"mag_disturbance_heading_deg", n.mag_disturbance_heading_deg}};
  j["config"] = c;
  return j;
}

Table1 table1_statistic(const io::Recording& rec) {
  Table1 out{};
  if (rec.rows.empty()) {
    return out;
  }
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (!rec.has_imu[s]) {
      continue;
    }
    for (const auto& row : rec.rows) {
      const auto& w = row[s].gyr_rad_s;
      out[s][0] += (w[0] - w[1]) * (w[0] - w[1]);
      out[s][1] += (w[0] - w[2]) * (w[0] - w[2]);
      out[s][2] += (w[1] - w[2]) * (w[1] - w[2]);
    }
    for (double& x : out[s]) {
      x /= static_cast<double>(rec.rows.size());
    }
  }
  return out;
}

}  // namespace legcal::sim
