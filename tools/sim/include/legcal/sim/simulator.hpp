// Lower-body simulator: pelvis (6 DOF), hip (3 DOF), knee (hinge or 3 DOF), three IMUs, exact kinematics.
// Frames and lever-arm names follow /work/shared/design/math.md. Segment frames: x anterior, y lateral (left
// leg, so lateral is +y), z superior; the global frame G is z up, gravity along -z.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "legcal/io/recording.hpp"

namespace legcal::sim {

inline constexpr double kGravity_mps2 = 9.81;
/// Earth field in G (y north, z up): a mid-latitude field with a downward inclination of about 63 degrees.
inline const Eigen::Vector3d kEarthField_ut{0.0, 20.0, -40.0};

/// All zero means noise-free. Biases and scale errors are drawn once per IMU and axis, N(0, value).
struct NoiseConfig {
  double gyr_noise_rad_s = 0.0;  ///< white noise std per sample
  double acc_noise_mps2 = 0.0;
  double gyr_bias_rad_s = 0.0;
  double acc_bias_mps2 = 0.0;
  double gyr_scale_err = 0.0;  ///< relative, per axis
  double acc_scale_err = 0.0;
  double acc_range_mps2 = 0.0;  ///< saturation; 0 = none
  double gyr_range_rad_s = 0.0;
  double mag_noise_ut = 0.0;
  double ori_tilt_rw_deg_sqrt_s = 0.0;  ///< orientation output: random walk of the tilt error, per IMU
  double ori_heading_offset_deg = 0.0;  ///< orientation output: constant heading error per IMU, N(0, value)
  /// Magnetic-disturbance episodes (a ferromagnetic object near one IMU): per IMU this many episodes of
  /// mag_disturbance_duration_s at random times, each adding a field of mag_disturbance_ut (random direction,
  /// fixed in G) to that IMU's magnetometer. A 9D filter is pulled by it: the orientation output's heading error
  /// ramps to +-mag_disturbance_heading_deg over the episode and decays afterwards (time constant 10 s).
  int mag_disturbance_episodes = 0;
  double mag_disturbance_duration_s = 5.0;
  double mag_disturbance_ut = 0.0;
  double mag_disturbance_heading_deg = 0.0;
};

/// One magnetic-disturbance episode of one IMU (see NoiseConfig).
struct MagDisturbance {
  int imu = 0;  ///< 0 = A, 1 = B, 2 = C
  double t0_s = 0.0;
  double t1_s = 0.0;
  std::array<double, 3> field_G_ut{};  ///< added field, global frame
  double heading_peak_deg = 0.0;       ///< signed heading error of the orientation output at t1
};

/// Consumer MEMS IMU (InvenSense ICM-20948 datasheet figures) sampled at `rate_hz`; see the .cpp for sources.
[[nodiscard]] NoiseConfig consumer_mems(double rate_hz = 100.0);

struct SimConfig {
  int motion_type = 0;  ///< 0 = rich, well-excited motion; 1, 2 = the paper's types
  std::uint64_t seed = 1;
  double duration_s = 60.0;
  double rate_hz = 100.0;
  bool knee_hinge = true;       ///< types 0 and 1 only: type 2 always has a 3-DOF knee, as in the paper
  bool random_mounting = true;  ///< random IMU-to-segment orientation; false = IMU axes equal segment axes
  /// Random mounting: IMU z is the skin normal, x points up the segment, then a uniform in-plane rotation of at
  /// most this many degrees (a garment pocket fixes it only roughly; 180 = any) and a tilt of up to 10 degrees.
  double mount_in_plane_max_deg = 30.0;
  /// Each joint DOF moved on its own before the main motion (how joint axes are found). Unset: on for types 1
  /// and 2, off for type 0. Its windows are listed in Truth::isolation.
  std::optional<bool> axis_isolation;
  NoiseConfig noise;
  bool with_orientation = true;
  bool with_mag = true;
  std::optional<std::array<double, 3>> l_mA, l_mB;  ///< force these true hip lever arms (paper Fig. 6)
};

/// One DOF moved alone during the axis-isolation phase; everything else holds its rest value.
struct IsolationWindow {
  std::string dof;  ///< "hip_flex", "hip_abd", "hip_rot", "knee_flex", "knee_abd", "knee_rot"
  double t0_s = 0.0;
  double t1_s = 0.0;
};

struct Truth {
  /// Knee vectors in the hinge convention: shifted along the knee axis to Seel's closest point (math.md (11)-(12)).
  /// For a 3-DOF knee they equal the anatomical ones.
  std::array<double, 3> l_mA{}, l_mB{}, l_nB{}, l_nC{};
  std::array<double, 3> l_nB_anatomical{}, l_nC_anatomical{};  ///< the simulated knee centre
  std::array<double, 3> hip_axis_B{};                          ///< hip flexion axis (unit), B frame
  std::array<double, 3> knee_axis_B{};  ///< knee flexion axis (unit), B frame (at zero knee abd/rot for 3 DOF)
  std::array<double, 3> knee_axis_C{};  ///< knee flexion axis (unit), C frame
  bool knee_hinge = true;
  double hinge_shift_m = 0.0;  ///< s of the hinge convention: l_nB = l_nB_anatomical - s knee_axis_B
  // Geometry echo, for evaluation and plots.
  double thigh_length_m = 0.0;
  double knee_axis_tilt_deg = 0.0;  ///< angle between knee axis and hip flexion axis
  std::array<double, 3> hip_centre_pelvis_m{};
  std::array<std::array<double, 3>, io::kImuCount> imu_pos_segment_m{};  ///< IMU origin in its segment frame
  std::array<std::array<double, 4>, io::kImuCount> mount_quat_wxyz{};    ///< R_segment_IMU
  double main_motion_start_s = 0.0;                                      ///< end of the isolation phase (0 without one)
  std::vector<IsolationWindow> isolation;
  std::vector<MagDisturbance> mag_disturbances;
};

/// Exact kinematic state of one IMU. omega/alpha are in the IMU frame; p, v, a in G.
struct ImuKinematics {
  Eigen::Matrix3d R_GS = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d alpha_rad_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_mps2 = Eigen::Vector3d::Zero();
  /// What an ideal accelerometer reads: R_GS^T (a - g).
  [[nodiscard]] Eigen::Vector3d specific_force_mps2() const;
};

struct BodyState {
  std::array<ImuKinematics, io::kImuCount> imu;
  Eigen::Vector3d hip_centre_G_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d knee_centre_G_m = Eigen::Vector3d::Zero();  ///< anatomical knee centre
};

/// The deterministic body model behind simulate(): geometry and joint trajectories drawn from the seed.
/// Exposed so that tests can query the true state at any time, not only at sample instants.
class LowerBodyModel {
 public:
  explicit LowerBodyModel(const SimConfig& config);
  ~LowerBodyModel();
  LowerBodyModel(const LowerBodyModel&) = delete;
  LowerBodyModel& operator=(const LowerBodyModel&) = delete;
  LowerBodyModel(LowerBodyModel&&) noexcept;
  LowerBodyModel& operator=(LowerBodyModel&&) noexcept;

  [[nodiscard]] BodyState evaluate(double t_s) const;
  [[nodiscard]] const Truth& truth() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct SimOutput {
  io::Recording rec;
  Truth truth;
};

/// Throws std::invalid_argument on a configuration that cannot be simulated (bad type, rate, duration).
[[nodiscard]] SimOutput simulate(const SimConfig& config);

[[nodiscard]] nlohmann::json truth_to_json(const Truth& truth, const SimConfig& config);

/// Paper Table 1: per IMU (A, B, C), mean over samples of (w1-w2)^2, (w1-w3)^2, (w2-w3)^2 of the gyro
/// components in the IMU frame, rad^2/s^2. IMUs without data give zeros.
using Table1 = std::array<std::array<double, 3>, io::kImuCount>;
[[nodiscard]] Table1 table1_statistic(const io::Recording& rec);

}  // namespace legcal::sim
