// Drift watch: after a verified calibration, is the live stream still consistent with the lever arms the suit
// holds? A strap that slips moves its IMU on the segment, so both lever arms of that IMU change by the same
// displacement (each is the vector from a joint centre to the IMU, in the IMU's frame).
//
// Per sample (signals smoothed and the gyro differentiated by a streaming Savitzky-Golay filter, as the
// calibration does), the rotation-free joint-centre residuals of both joints (Seel's model, models/seel.hpp: the
// norms of the joint centre's specific force seen from the two segments agree), linearised in a displacement d_A,
// d_B, d_C of each IMU on its segment (d_B enters both joints):
//     r_hip + J_hip,A d_A + J_hip,B d_B = 0,    r_knee + J_knee,B d_B + J_knee,C d_C = 0.
// Orientation-free on purpose: the hub's heading drifts during gait, the specific-force norms do not.
//   1. Warm-up (warmup_s): the normal equations of these 9 unknowns over the whole span give the baseline, the
//      displacement the live motion asks for against the held lever arms (the calibration window's own error and
//      mean soft-tissue pose, the model's bias on this motion). The lever arms plus the baseline are what is
//      watched from, so the watch sees changes, not the calibration's absolute error (the gate's job).
//   2. Watching: the same normal equations as exponentially weighted sums (time constant_s), each joint's rows
//      normalised by its residual variance from the warm-up and Huber-weighted (heel strikes, wobble), with a
//      zero-mean prior of prior_sigma_m per component, so that directions the motion does not excite stay at zero.
//      An IMU is reported when its estimated displacement along its segment (or in 3-D, along_segment off) stays
//      above threshold_m, significant in its own covariance (min_z) and well determined (max_sigma_m), for hold_s.
//      One report per arming: which IMU moved, by how much, when.
//
// Header-only, fixed-size (9x9 sums, six 2m+1-sample filter rings), no heap, float-clean: the hub can run it too.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>

#include "legcal/kinematics/differentiator.hpp"
#include "legcal/models/seel.hpp"
#include "legcal/types.hpp"

namespace legcal::drift {

template <typename S>
struct DriftParams {
  S time_constant_s = S(6);      ///< memory of the running normal equations
  S prior_sigma_m = S(0.02);     ///< prior 1-sigma of each displacement component
  S threshold_m = S(0.010);      ///< an IMU displaced more than this is reported ...
  S hold_s = S(1.5);             ///< ... once it has stayed above it this long
  S warmup_s = S(15);            ///< the baseline's span: nothing is reported before (see DriftWatch)
  S baseline_prior_m = S(0.05);  ///< prior 1-sigma of the baseline offset
  S variance_time_s = S(30);     ///< memory of the residual variance estimate during the warm-up
  S max_rate_rad_s = S(20);      ///< samples with a faster (saturating, implausible) gyro are skipped
  S smoothing_s = S(0.15);       ///< Savitzky-Golay window (order 3) of the signals and the gyro's derivative
  S huber_k = S(1.5);            ///< residuals beyond huber_k sigma (heel strikes, wobble) are down-weighted
  S max_sigma_m = S(0.008);      ///< ... and the motion determines it this well (1-sigma, worst axis)
  /// IMUs that may be reported (bit i = IMU i). The pelvis' displacement enters the hip residual but is not
  /// reported by default: in gait the pelvis turns too little for its lever arm to be told from the thigh's
  /// (its 1-sigma is 7-20 mm where the thigh's and shank's are 2-6 mm), so a thigh slip could be blamed on it.
  std::uint8_t report_mask = 0b110;
  /// Test the displacement along each segment's long axis (thigh: hip to knee, l_mB - l_nB; shank: knee to the
  /// IMU, l_nC) instead of its 3-D size; the pelvis has no such axis and keeps the 3-D test.
  bool along_segment = true;
  S min_z = S(9);  ///< ... and the estimate is this far from zero in its own covariance (d^T C^-1 d)
};

enum class DriftState : std::uint8_t {
  kOff = 0,        ///< not armed (no verified lever arms)
  kWarmingUp = 1,  ///< armed, filling its sums
  kWatching = 2,   ///< consistent so far
  kSlipped = 3,    ///< an IMU was reported displaced (latched until re-armed)
};

[[nodiscard]] constexpr const char* to_string(DriftState s) noexcept {
  switch (s) {
    case DriftState::kOff: return "off";
    case DriftState::kWarmingUp: return "warming_up";
    case DriftState::kWatching: return "watching";
    case DriftState::kSlipped: return "slipped";
  }
  return "?";
}

/// What the watch says after a sample.
template <typename S>
struct DriftStatus {
  DriftState state = DriftState::kOff;
  std::uint32_t samples = 0;                        ///< samples used since armed
  S watched_s = S(0);                               ///< stream time since armed
  std::array<Vec3<S>, kImuCount> displacement_m{};  ///< current estimate per IMU (its own frame)
  std::array<S, kImuCount> displacement_sigma_m{};  ///< its 1-sigma (white-residual bound, largest axis)
  std::array<S, kImuCount> z{};                     ///< d_i^T C_ii^-1 d_i (white-residual covariance)
  std::array<S, kImuCount> above_s{};               ///< how long |d_i| has been above the threshold
  std::array<S, 2> residual_rms_mps2{};             ///< hip, knee: running RMS of the residual
  /// Per IMU, the displacement the warm-up's stream asked for against the held lever arms: how far the live
  /// motion disagrees with the calibration (its window's mean soft-tissue pose, its error). Watched from.
  std::array<Vec3<S>, kImuCount> baseline_m{};
  std::int8_t moved_imu = -1;            ///< 0..2 once kSlipped
  S moved_at_s = S(0);                   ///< watched_s at the report
  Vec3<S> moved_by_m = Vec3<S>::Zero();  ///< the estimate at the report
};

template <typename S>
class DriftWatch {
 public:
  using Mat9 = Eigen::Matrix<S, 9, 9>;
  using Vec9 = Eigen::Matrix<S, 9, 1>;

  DriftWatch() noexcept { disarm(); }

  /// Starts watching against these lever arms at sample period dt_s (> 0). Everything before is forgotten.
  void arm(const LeverArms<S>& lever, S dt_s, const DriftParams<S>& params = DriftParams<S>{}) noexcept {
    lever_ = lever;
    params_ = params;
    dt_s_ = dt_s > S(0) ? dt_s : S(0.01);
    const auto sg = Sg::make(Sg::half_width_for(params_.smoothing_s, dt_s_), 3, dt_s_);
    for (std::size_t i = 0; i < kImuCount; ++i) {
      // A window the filter cannot take (a very low rate) falls back to the shortest one.
      const Sg f = sg ? *sg : *Sg::make(2, 3, dt_s_);
      acc_f_[i] = Stream(f);
      gyr_f_[i] = Stream(f);
    }
    h_.setZero();
    g_.setZero();
    ref_ = lever;
    axis_[0].setZero();
    const Vec3<S> thigh = lever.l_mb_m - lever.l_nb_m;
    axis_[1] = thigh.norm() > S(0.05) ? Vec3<S>(thigh.normalized()) : Vec3<S>::Zero();
    axis_[2] = lever.l_nc_m.norm() > S(0.05) ? Vec3<S>(lever.l_nc_m.normalized()) : Vec3<S>::Zero();
    gap();
    var_ = {S(0), S(0)};
    var_weight_ = S(0);
    status_ = DriftStatus<S>{};
    status_.state = DriftState::kWarmingUp;
  }
  void disarm() noexcept {
    status_ = DriftStatus<S>{};
    gap();
  }
  [[nodiscard]] bool armed() const noexcept { return status_.state != DriftState::kOff; }
  [[nodiscard]] const DriftStatus<S>& status() const noexcept { return status_; }
  [[nodiscard]] const LeverArms<S>& lever_arms() const noexcept { return lever_; }

  /// A gap or a sample that cannot be used: the angular-acceleration difference starts again.
  void gap() noexcept {
    for (std::size_t i = 0; i < kImuCount; ++i) {
      acc_f_[i].reset();
      gyr_f_[i].reset();
    }
  }

  /// One sample of the three IMUs (specific force and angular rate, IMU frames), at the period given to arm().
  /// The residuals are formed one sample late (the gyro's central difference needs the next sample).
  const DriftStatus<S>& push(const std::array<Vec3<S>, kImuCount>& acc_mps2,
                             const std::array<Vec3<S>, kImuCount>& gyr_rad_s) noexcept {
    if (!armed()) {
      return status_;
    }
    for (std::size_t i = 0; i < kImuCount; ++i) {
      if (!acc_mps2[i].allFinite() || !gyr_rad_s[i].allFinite() || gyr_rad_s[i].norm() > params_.max_rate_rad_s) {
        gap();
        return status_;
      }
    }
    KinFrame<S> k;
    bool ready = true;
    for (std::size_t i = 0; i < kImuCount; ++i) {
      Vec3<S> unused;
      ready = acc_f_[i].push(acc_mps2[i], &k.imu[i].acc_mps2, &unused) && ready;
      ready = gyr_f_[i].push(gyr_rad_s[i], &k.imu[i].gyr_rad_s, &k.imu[i].alpha_rad_s2) && ready;
    }
    if (!ready) {
      return status_;
    }
    update(k);
    return status_;
  }

 private:
  static constexpr int kMaxHalfWidth = 20;
  using Sg = kinematics::SavitzkyGolay<S, kMaxHalfWidth>;
  using Stream = kinematics::StreamingSavitzkyGolay<S, kMaxHalfWidth>;

  void update(const KinFrame<S>& k) noexcept {
    const auto hip = models::seel_residual(k.imu[0], k.imu[1], ref_.l_ma_m, ref_.l_mb_m);
    const auto knee = models::seel_residual(k.imu[1], k.imu[2], ref_.l_nb_m, ref_.l_nc_m);
    ++status_.samples;
    status_.watched_s += dt_s_;
    const bool warming = status_.watched_s < params_.warmup_s;
    // Residual variances: a running mean of r^2 while warming up (then frozen), so that the weights say what
    // the consistent suit looked like.
    if (warming) {
      const S a = dt_s_ / params_.variance_time_s;
      const S w = var_weight_ + a * (S(1) - var_weight_);
      var_[0] += (hip.e * hip.e - var_[0]) * (a / w);
      var_[1] += (knee.e * knee.e - var_[1]) * (a / w);
      var_weight_ = w;
    }
    const S floor = S(1e-6);
    // Huber weights on top: heel strikes and wobble are short and large, a slip is small and lasting.
    auto huber = [this](S e, S var) {
      const S c = params_.huber_k * std::sqrt(var);
      const S a = std::fabs(e);
      return a > c && a > S(0) ? c / a : S(1);
    };
    const S w_hip = huber(hip.e, var_[0]) / (var_[0] + floor);
    const S w_knee = huber(knee.e, var_[1]) / (var_[1] + floor);
    Eigen::Matrix<S, 1, 9> j_hip = Eigen::Matrix<S, 1, 9>::Zero();
    Eigen::Matrix<S, 1, 9> j_knee = Eigen::Matrix<S, 1, 9>::Zero();
    j_hip.template segment<6>(0) = hip.de_dx;
    j_knee.template segment<6>(3) = knee.de_dx;
    // The warm-up keeps everything (its sums give the baseline); watching forgets with time_constant_s.
    const S lambda = warming ? S(1) : std::exp(-dt_s_ / params_.time_constant_s);
    h_ *= lambda;
    g_ *= lambda;
    h_.noalias() += w_hip * j_hip.transpose() * j_hip + w_knee * j_knee.transpose() * j_knee;
    g_.noalias() -= w_hip * j_hip.transpose() * hip.e + w_knee * j_knee.transpose() * knee.e;
    status_.residual_rms_mps2 = {std::sqrt(var_[0]), std::sqrt(var_[1])};

    // The estimate, once per 10 samples (a 9x9 Cholesky): enough for a report within a fraction of hold_s.
    if (status_.samples % 10U != 0U) {
      return;
    }
    const S step_s = S(10) * dt_s_;
    if (warming) {
      return;
    }
    if (status_.state == DriftState::kWarmingUp) {
      // End of the warm-up: the baseline (the offset the warm-up's stream asks for, with a loose prior), then
      // watch for changes from the lever arms it gives, with fresh sums.
      Mat9 b = h_;
      b.diagonal().array() += S(1) / (params_.baseline_prior_m * params_.baseline_prior_m);
      const Eigen::LLT<Mat9> lb(b);
      if (lb.info() == Eigen::Success) {
        const Vec9 d0 = lb.solve(g_);
        for (std::size_t i = 0; i < kImuCount; ++i) {
          status_.baseline_m[i] = d0.template segment<3>(static_cast<Eigen::Index>(3 * i));
        }
        ref_.l_ma_m = lever_.l_ma_m + status_.baseline_m[0];
        ref_.l_mb_m = lever_.l_mb_m + status_.baseline_m[1];
        ref_.l_nb_m = lever_.l_nb_m + status_.baseline_m[1];
        ref_.l_nc_m = lever_.l_nc_m + status_.baseline_m[2];
      }
      h_.setZero();
      g_.setZero();
      status_.state = DriftState::kWatching;
      return;
    }
    Mat9 a = h_;
    a.diagonal().array() += S(1) / (params_.prior_sigma_m * params_.prior_sigma_m);
    const Eigen::LLT<Mat9> llt(a);
    if (llt.info() != Eigen::Success) {
      return;
    }
    const Vec9 d = llt.solve(g_);
    const Mat9 cov = llt.solve(Mat9::Identity());
    for (std::size_t i = 0; i < kImuCount; ++i) {
      const auto b = static_cast<Eigen::Index>(3 * i);
      status_.displacement_m[i] = d.template segment<3>(b);
      const Eigen::Matrix<S, 3, 3> c = cov.template block<3, 3>(b, b);
      S size_m = S(0);
      if (params_.along_segment && axis_[i].squaredNorm() > S(0.5)) {
        // A strap slips along its segment: the component along the segment's long axis, with its own variance,
        // carries the slip and leaves out two axes of soft-tissue motion and noise.
        const S v = axis_[i].dot(c * axis_[i]);
        size_m = std::fabs(axis_[i].dot(status_.displacement_m[i]));
        status_.displacement_sigma_m[i] = std::sqrt(v);
        status_.z[i] = v > S(0) ? size_m * size_m / v : S(0);
      } else {
        const Eigen::LLT<Eigen::Matrix<S, 3, 3>> lc(c);
        size_m = status_.displacement_m[i].norm();
        status_.displacement_sigma_m[i] = std::sqrt(c.diagonal().maxCoeff());
        status_.z[i] =
            lc.info() == Eigen::Success ? status_.displacement_m[i].dot(lc.solve(status_.displacement_m[i])) : S(0);
      }
      if (size_m > params_.threshold_m && status_.z[i] > params_.min_z &&
          status_.displacement_sigma_m[i] < params_.max_sigma_m) {
        status_.above_s[i] += step_s;
      } else {
        status_.above_s[i] = S(0);
      }
    }
    if (status_.state != DriftState::kWatching) {
      return;
    }
    // The IMU longest above the threshold (the largest displacement among equals) is the one that moved.
    int best = -1;
    for (std::size_t i = 0; i < kImuCount; ++i) {
      if (status_.above_s[i] < params_.hold_s || (params_.report_mask & (1U << i)) == 0U) {
        continue;
      }
      if (best < 0 ||
          status_.displacement_m[i].norm() > status_.displacement_m[static_cast<std::size_t>(best)].norm()) {
        best = static_cast<int>(i);
      }
    }
    if (best >= 0) {
      status_.state = DriftState::kSlipped;
      status_.moved_imu = static_cast<std::int8_t>(best);
      status_.moved_at_s = status_.watched_s;
      status_.moved_by_m = status_.displacement_m[static_cast<std::size_t>(best)];
    }
  }

  LeverArms<S> lever_{};
  std::array<Vec3<S>, kImuCount> axis_{};  ///< each IMU's segment axis in its frame (zero: none)
  LeverArms<S> ref_{};  ///< the held lever arms plus the baseline once warmed up: what the residuals use
  DriftParams<S> params_{};
  S dt_s_ = S(0.01);
  Mat9 h_ = Mat9::Zero();
  Vec9 g_ = Vec9::Zero();
  std::array<Stream, kImuCount> acc_f_{Stream(*Sg::make(2, 3, S(0.01))), Stream(*Sg::make(2, 3, S(0.01))),
                                       Stream(*Sg::make(2, 3, S(0.01)))};
  std::array<Stream, kImuCount> gyr_f_{Stream(*Sg::make(2, 3, S(0.01))), Stream(*Sg::make(2, 3, S(0.01))),
                                       Stream(*Sg::make(2, 3, S(0.01)))};
  std::array<S, 2> var_{};
  S var_weight_ = S(0);
  DriftStatus<S> status_{};
};

}  // namespace legcal::drift
