// Shared value types. Scalar is float on the hub and double on the host; every type is fixed-size.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace legcal {

template <typename S>
using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S>
using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S>
using Quat = Eigen::Quaternion<S>;
template <typename S, int N>
using VecN = Eigen::Matrix<S, N, 1>;
template <typename S, int N>
using MatN = Eigen::Matrix<S, N, N>;

/// IMU slots. A = pelvis, B = thigh (upper leg), C = shank (lower leg).
enum class ImuId : std::uint8_t { kA = 0, kB = 1, kC = 2 };
inline constexpr std::size_t kImuCount = 3;
[[nodiscard]] constexpr std::size_t index(ImuId id) noexcept {
  return static_cast<std::size_t>(id);
}

/// Joints: m = hip (between A and B, spheroidal), n = knee (between B and C, hinge-like).
enum class Joint : std::uint8_t { kHip = 0, kKnee = 1 };

/// What one IMU tells about its segment at one instant, in the IMU's own frame.
template <typename S>
struct ImuKin {
  Vec3<S> acc_mps2 = Vec3<S>::Zero();      ///< specific force (gravity included, +9.81 up at rest)
  Vec3<S> gyr_rad_s = Vec3<S>::Zero();     ///< angular rate
  Vec3<S> alpha_rad_s2 = Vec3<S>::Zero();  ///< angular acceleration, derived from the gyro
  Quat<S> q_gs = Quat<S>::Identity();      ///< orientation R_GS: IMU frame -> global frame (z up)
};

/// All three IMUs at one sample instant.
template <typename S>
struct KinFrame {
  std::array<ImuKin<S>, kImuCount> imu;
  [[nodiscard]] const ImuKin<S>& operator[](ImuId id) const noexcept { return imu[index(id)]; }
  [[nodiscard]] ImuKin<S>& operator[](ImuId id) noexcept { return imu[index(id)]; }
};

/// The 12 calibration parameters, in this fixed order: l_mA, l_mB, l_nB, l_nC (metres, each in its IMU's frame,
/// vector from the joint centre to the IMU).
template <typename S>
struct LeverArms {
  Vec3<S> l_ma_m = Vec3<S>::Zero();
  Vec3<S> l_mb_m = Vec3<S>::Zero();
  Vec3<S> l_nb_m = Vec3<S>::Zero();
  Vec3<S> l_nc_m = Vec3<S>::Zero();

  [[nodiscard]] VecN<S, 12> stacked() const noexcept {
    VecN<S, 12> x;
    x << l_ma_m, l_mb_m, l_nb_m, l_nc_m;
    return x;
  }
  [[nodiscard]] static LeverArms from_stacked(const VecN<S, 12>& x) noexcept {
    LeverArms l;
    l.l_ma_m = x.template segment<3>(0);
    l.l_mb_m = x.template segment<3>(3);
    l.l_nb_m = x.template segment<3>(6);
    l.l_nc_m = x.template segment<3>(9);
    return l;
  }
};

/// Parameter names in stacked order, for reports ("l_nB.x").
inline constexpr std::array<const char*, 12> kLeverArmParamNames = {"l_mA.x", "l_mA.y", "l_mA.z", "l_mB.x",
                                                                    "l_mB.y", "l_mB.z", "l_nB.x", "l_nB.y",
                                                                    "l_nB.z", "l_nC.x", "l_nC.y", "l_nC.z"};

}  // namespace legcal
