// Orientation filter for one IMU (6D: gyro + acc, 9D: + magnetometer), float-first, allocation-free.
//
// Design (own implementation; the ideas of splitting the problem follow Laidig and Seel's VQF, 2023):
//   q_GS = Rz(heading) * q_EI * q_IS
// q_IS is pure strapdown integration of the bias-corrected gyro into an "almost inertial" frame I. Gravity is
// fixed in the true global frame, so in I it only drifts as slowly as the gyro error: a long low-pass of the
// accelerometer taken *in I* averages out the motion's own accelerations (their integral is a bounded velocity)
// without the lag a body-frame low-pass would add during rotation. q_EI is a tilt-only correction that keeps this
// filtered gravity on +z. The same correction, read as a rate, is a measurement of the horizontal gyro bias while
// moving; at rest the gyro mean measures all three components. Heading is a single angle about z, pulled
// towards magnetic north (ENU: x east, y north, z up) unless the field's norm or dip says it is disturbed; a
// field that stays consistent while the sensor moves is accepted as the new reference.
//
// Filters are in update form (y += a (x - y), or its second-order state-variable analogue): with a ~ 1e-3 per
// sample they keep float precision, where a direct-form biquad at this ratio of cut-off to rate would need double.
#pragma once

#include <cmath>
#include <cstdint>

#include "legcal/types.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::fusion {

enum class FusionError : std::uint8_t {
  kBadSamplePeriod,  ///< sample period not finite or not > 0
  kBadParams,        ///< a time constant, threshold or sigma not finite or not > 0
  kNonFiniteInput,   ///< a gyro/acc/mag sample had NaN or Inf: the sample was skipped, the state is unchanged
};

[[nodiscard]] constexpr const char* to_string(FusionError e) noexcept {
  switch (e) {
    case FusionError::kBadSamplePeriod: return "bad_sample_period";
    case FusionError::kBadParams: return "bad_params";
    case FusionError::kNonFiniteInput: return "non_finite_input";
  }
  return "unknown";
}

/// Filter parameters. One default set serves every recording (BROAD: README table); times in seconds.
template <typename S>
struct Params {
  /// Inclination correction: time constant of the low-pass applied to the accelerometer in frame I (second
  /// order, damping 1/sqrt(2), natural frequency sqrt(2)/tau). Longer rejects more motion acceleration, shorter
  /// follows gyro drift faster.
  S tau_acc_s = S(3);
  /// Heading correction towards magnetic north (first-order time constant).
  S tau_mag_s = S(9);
  /// Start-up: the acc in I is averaged (plain mean) for this long before the low-pass takes over.
  S acc_startup_s = S(2);

  bool motion_bias_estimation = true;  ///< horizontal bias from the inclination correction while moving
  bool rest_bias_estimation = true;    ///< all three bias components from the gyro mean at rest
  bool mag_disturbance_rejection = true;

  S bias_sigma_init_deg_s = S(0.5);      ///< prior 1-sigma of each bias component
  S bias_forgetting_time_s = S(1000);    ///< time for an unobserved bias variance to grow back to the prior
  S bias_vertical_forgetting = S(1e-4);  ///< relative growth of the variance about the vertical (not observable)
  S bias_sigma_motion_deg_s = S(0.05);   ///< noise of the inclination correction rate averaged over tau_acc_s
  S bias_sigma_rest_deg_s = S(0.03);     ///< measurement noise of the rest update (low-passed gyro)
  S bias_clip_deg_s = S(2);              ///< bias estimate is clamped to +-this per axis
  /// In-motion bias updates are down-weighted by how far |acc| is from g: the noise of the correction rate grows
  /// by (1 + d / th^2), d the low-passed (|acc| - g)^2 (rest_filter_tau_s). On gait the shank's periodic
  /// acceleration otherwise leaks into the correction rate in step with the regressor and pulls the bias.
  S bias_motion_acc_th_mps2 = S(2);
  /// ... and by the rotation rate: a further factor (1 + |w|^2 / th^2), |w| low-passed the same way.
  S bias_motion_gyr_th_deg_s = S(1000);

  S rest_filter_tau_s = S(0.5);  ///< low-pass of gyro/acc and of their squared deviations for rest detection
  S rest_th_gyr_deg_s = S(2);    ///< rest if gyro deviation and gyro mean are below this ...
  S rest_th_acc_mps2 = S(0.5);   ///< ... and the acc deviation is below this ...
  S rest_min_time_s = S(1.5);    ///< ... for at least this long; the rest update then uses only samples inside
                                 ///< the confirmed block (its own mean restarts when rest is confirmed)

  S mag_filter_tau_s = S(0.05);      ///< low-pass of field norm and dip before comparing them with the reference
  S mag_norm_th = S(0.1);            ///< disturbed if |norm - ref| > this fraction of the reference norm ...
  S mag_dip_th_deg = S(10);          ///< ... or |dip - ref dip| > this
  S mag_min_undisturbed_s = S(0.5);  ///< a matching field must last this long before heading uses it again
  S mag_new_time_s = S(20);          ///< a new, consistent field is accepted after this long in motion ...
  S mag_new_first_time_s = S(5);     ///< ... or this long for the first new field (the start may be disturbed)
  S mag_new_min_gyr_deg_s = S(20);   ///< "in motion" for accepting a new field
  S mag_max_rejection_s = S(60);     ///< after this long disturbed, the field is used anyway, with reduced gain
  S mag_rejection_factor = S(2);     ///< gain divisor then; rejection time also decays this much faster
  S mag_ref_tau_s = S(300);          ///< slow adaptation of the reference while undisturbed

  S valid_after_s = S(2);  ///< inclination valid once the acc filter has seen this much time (at least one sample)
};

/// Everything that changes per sample, as a plain struct: snapshot it with state(), replay with set_state().
template <typename S>
struct State {
  Quat<S> q_is = Quat<S>::Identity();  ///< strapdown orientation: sensor -> almost inertial frame I
  Quat<S> q_ei = Quat<S>::Identity();  ///< tilt correction: I -> inclination-corrected frame E
  S heading_rad = S(0);                ///< rotation about +z from E to the global frame (9D only)

  Vec3<S> acc_i_lp = Vec3<S>::Zero();  ///< acc in I, low-passed (m/s^2), and its rate (m/s^3): filter state
  Vec3<S> acc_i_lp_rate = Vec3<S>::Zero();
  Mat3<S> r_is_lp = Mat3<S>::Zero();  ///< R_IS through the same filter as acc: the bias update's model
  Mat3<S> r_is_lp_rate = Mat3<S>::Zero();
  Vec3<S> rb_i_lp = Vec3<S>::Zero();  ///< R_IS * bias through the same filter (rad/s)
  Vec3<S> rb_i_lp_rate = Vec3<S>::Zero();
  std::uint32_t acc_count = 0;  ///< acc samples used

  Vec3<S> bias_rad_s = Vec3<S>::Zero();
  Mat3<S> bias_p = Mat3<S>::Zero();  ///< bias covariance, (rad/s)^2
  S motion_acc_dev2 = S(0);          ///< low-passed (|acc| - g)^2, (m/s^2)^2: weight of the in-motion bias update
  S motion_gyr2 = S(0);              ///< low-passed |gyr|^2, (rad/s)^2: the same

  bool started = false;  ///< false at start: the first sample defines the first instant (no rotation before it)

  Vec3<S> rest_gyr_lp = Vec3<S>::Zero();
  Vec3<S> rest_acc_lp = Vec3<S>::Zero();
  Vec3<S> rest_gyr_mean = Vec3<S>::Zero();  ///< mean gyro of the confirmed rest block so far
  std::uint32_t rest_count = 0;             ///< samples in it
  S rest_gyr_dev2 = S(0);                   ///< low-passed squared deviations, (rad/s)^2 and (m/s^2)^2
  S rest_acc_dev2 = S(0);
  S rest_time_s = S(0);
  bool rest = false;
  bool rest_init = false;

  S mag_norm_lp_ut = S(0);
  S mag_dip_lp_rad = S(0);
  S mag_ref_norm_ut = S(0);
  S mag_ref_dip_rad = S(0);
  S mag_cand_norm_ut = S(0);
  S mag_cand_dip_rad = S(0);
  S mag_cand_time_s = S(0);
  S mag_undisturbed_s = S(0);
  S mag_rejection_s = S(0);
  std::uint32_t mag_count = 0;  ///< field samples used for heading (running mean until tau_mag takes over)
  bool mag_ref_valid = false;
  bool mag_tilt_settled = false;  ///< heading mean restarted once the tilt became valid
  bool mag_new_accepted = false;  ///< a new field was accepted once: later ones need mag_new_time_s
  bool mag_disturbed = false;

  S elapsed_s = S(0);                  ///< time since start or reset, counted up to valid_after_s only
  std::uint32_t rejected_samples = 0;  ///< non-finite inputs skipped
};

/// One IMU's filter. Construct with make(); update() once per sample at the fixed period given there.
template <typename S>
class OrientationFilter {
 public:
  [[nodiscard]] static Expected<OrientationFilter, FusionError> make(const Params<S>& params,
                                                                     S sample_period_s) noexcept {
    if (!(sample_period_s > S(0)) || !std::isfinite(sample_period_s)) {
      return make_unexpected(FusionError::kBadSamplePeriod);
    }
    const S positives[] = {params.tau_acc_s,
                           params.tau_mag_s,
                           params.bias_sigma_init_deg_s,
                           params.bias_forgetting_time_s,
                           params.bias_sigma_motion_deg_s,
                           params.bias_sigma_rest_deg_s,
                           params.bias_clip_deg_s,
                           params.bias_motion_acc_th_mps2,
                           params.bias_motion_gyr_th_deg_s,
                           params.rest_filter_tau_s,
                           params.rest_th_gyr_deg_s,
                           params.rest_th_acc_mps2,
                           params.mag_filter_tau_s,
                           params.mag_norm_th,
                           params.mag_dip_th_deg,
                           params.mag_new_time_s,
                           params.mag_new_first_time_s,
                           params.mag_rejection_factor,
                           params.mag_ref_tau_s};
    for (const S v : positives) {
      if (!(v > S(0)) || !std::isfinite(v)) {
        return make_unexpected(FusionError::kBadParams);
      }
    }
    const S non_negatives[] = {params.acc_startup_s,         params.bias_vertical_forgetting,
                               params.rest_min_time_s,       params.mag_min_undisturbed_s,
                               params.mag_new_min_gyr_deg_s, params.mag_max_rejection_s,
                               params.valid_after_s};
    for (const S v : non_negatives) {
      if (!(v >= S(0)) || !std::isfinite(v)) {
        return make_unexpected(FusionError::kBadParams);
      }
    }
    OrientationFilter f;
    f.params_ = params;
    f.dt_s_ = sample_period_s;
    const S dt = sample_period_s;
    const S w_acc = std::sqrt(S(2)) / params.tau_acc_s;
    f.lp_a1_ = w_acc * w_acc * dt;
    f.lp_a2_ = std::sqrt(S(2)) * w_acc * dt;
    f.startup_samples_ = static_cast<std::uint32_t>(params.acc_startup_s / dt + S(0.5));
    f.k_mag_ = gain(dt, params.tau_mag_s);
    f.a_rest_ = gain(dt, params.rest_filter_tau_s);
    f.a_mag_lp_ = gain(dt, params.mag_filter_tau_s);
    f.a_mag_ref_ = gain(dt, params.mag_ref_tau_s);
    const S sigma_init = deg(params.bias_sigma_init_deg_s);
    f.p_init_ = sigma_init * sigma_init;
    f.q_bias_ = f.p_init_ * dt / params.bias_forgetting_time_s;
    const S sm = deg(params.bias_sigma_motion_deg_s);
    const S sr = deg(params.bias_sigma_rest_deg_s);
    // The correction rate is not white: it is smooth over about tau_acc, so one sample carries only dt/tau_acc of
    // an independent measurement. Scaling its variance accordingly keeps the gain (and the result) independent of
    // the sample rate and stops the bias from chasing slow motion accelerations.
    f.r_motion_ = sm * sm * (params.tau_acc_s / dt);
    f.r_rest_ = sr * sr;
    f.bias_clip_rad_s_ = deg(params.bias_clip_deg_s);
    f.rest_th_gyr2_ = square(deg(params.rest_th_gyr_deg_s));
    f.rest_th_acc2_ = square(params.rest_th_acc_mps2);
    f.mag_dip_th_rad_ = deg(params.mag_dip_th_deg);
    f.mag_new_min_gyr_rad_s_ = deg(params.mag_new_min_gyr_deg_s);
    f.inv_motion_acc_th2_ = S(1) / square(params.bias_motion_acc_th_mps2);
    f.inv_motion_gyr_th2_ = S(1) / square(deg(params.bias_motion_gyr_th_deg_s));
    f.reset();
    return f;
  }

  /// Back to the initial state (identity, no bias, no reference field); parameters are kept.
  void reset() noexcept {
    state_ = State<S>{};
    state_.bias_p = Mat3<S>::Identity() * p_init_;
  }

  /// 6D update: gyro (rad/s) and specific force (m/s^2, +g up at rest), both in the sensor frame.
  [[nodiscard]] Expected<void, FusionError> update(const Vec3<S>& gyr_rad_s, const Vec3<S>& acc_mps2) noexcept {
    if (!gyr_rad_s.allFinite() || !acc_mps2.allFinite()) {
      ++state_.rejected_samples;
      return make_unexpected(FusionError::kNonFiniteInput);
    }
    update_rest(gyr_rad_s, acc_mps2);
    // acc and gyro of one sample belong to the instant t_k. A MEMS rate sample is the mean over the interval
    // before it (its digital low-pass), so it carries the orientation from t_(k-1) to t_k; then the acc is compared
    // with the orientation at its own instant (not with the one a period earlier, which on a shank turning at
    // 5 rad/s is 3 deg off). The output is the orientation at t_k. (On BROAD, the rate's mean with the previous
    // sample fits worse: inclination 0.87 against 0.71 deg.)
    integrate_gyro(gyr_rad_s);
    correct_inclination(acc_mps2);
    if (state_.elapsed_s < params_.valid_after_s) {
      state_.elapsed_s += dt_s_;  // only compared with valid_after_s; a float that kept growing would stall
    }
    return {};
  }

  /// 9D update: as above plus the magnetic field (any unit, uT by convention; a zero field is ignored).
  [[nodiscard]] Expected<void, FusionError> update(const Vec3<S>& gyr_rad_s, const Vec3<S>& acc_mps2,
                                                   const Vec3<S>& mag_ut) noexcept {
    if (!mag_ut.allFinite()) {
      ++state_.rejected_samples;
      return make_unexpected(FusionError::kNonFiniteInput);
    }
    auto r = update(gyr_rad_s, acc_mps2);
    if (!r) {
      return r;
    }
    correct_heading(gyr_rad_s, mag_ut);
    return {};
  }

  /// Sensor -> E: inclination right, heading that of the gyro's start (6D output; no magnetometer involved).
  [[nodiscard]] Quat<S> quat_6d() const noexcept { return (state_.q_ei * state_.q_is).normalized(); }
  /// Sensor -> ENU (x east, y north, z up) once a field has been seen; equals quat_6d() rotated about z.
  [[nodiscard]] Quat<S> quat_9d() const noexcept {
    const S h = state_.heading_rad / S(2);
    const Quat<S> qz(std::cos(h), S(0), S(0), std::sin(h));
    return (qz * state_.q_ei * state_.q_is).normalized();
  }

  /// Inclination is trustworthy (the acc filter has settled after start or reset).
  [[nodiscard]] bool valid() const noexcept {
    return state_.acc_count > 0 && state_.elapsed_s >= params_.valid_after_s;
  }
  /// Heading is referenced to magnetic north (at least one undisturbed field sample used).
  [[nodiscard]] bool heading_valid() const noexcept { return valid() && state_.mag_count > 0; }
  [[nodiscard]] bool rest() const noexcept { return state_.rest; }
  [[nodiscard]] bool mag_disturbed() const noexcept { return state_.mag_disturbed; }
  [[nodiscard]] Vec3<S> bias_rad_s() const noexcept { return state_.bias_rad_s; }
  /// 1-sigma of the bias estimate, the largest over the axes (rad/s).
  [[nodiscard]] S bias_sigma_rad_s() const noexcept { return std::sqrt(state_.bias_p.diagonal().maxCoeff()); }

  [[nodiscard]] const State<S>& state() const noexcept { return state_; }
  void set_state(const State<S>& s) noexcept { state_ = s; }
  [[nodiscard]] const Params<S>& params() const noexcept { return params_; }
  [[nodiscard]] S sample_period_s() const noexcept { return dt_s_; }

 private:
  OrientationFilter() = default;

  static constexpr S kPi = S(3.14159265358979323846);
  [[nodiscard]] static S deg(S v) noexcept { return v * (kPi / S(180)); }
  [[nodiscard]] static S square(S v) noexcept { return v * v; }
  /// Discrete first-order gain for time constant tau: exact step response at the sample instants.
  [[nodiscard]] static S gain(S dt, S tau) noexcept { return S(1) - std::exp(-dt / tau); }
  [[nodiscard]] static S wrap(S a) noexcept {
    while (a > kPi) {
      a -= S(2) * kPi;
    }
    while (a < -kPi) {
      a += S(2) * kPi;
    }
    return a;
  }
  /// Counters run for months on the hub: wrapping to zero would restart the start-up means (and divide by 0).
  [[nodiscard]] static std::uint32_t saturating_increment(std::uint32_t n) noexcept {
    return n == UINT32_MAX ? n : n + 1U;
  }
  /// Running mean for the first samples, then the first-order gain: the start is not biased towards zero.
  [[nodiscard]] static S startup_gain(S a, std::uint32_t count) noexcept {
    const S mean = S(1) / static_cast<S>(count);
    return mean > a ? mean : a;
  }

  /// Second-order low-pass step, semi-implicit Euler: y_rate += w^2 dt (x - y) - 2 zeta w dt y_rate; y += dt y_rate.
  template <typename V>
  void lowpass2(V* y, V* y_rate, const V& x) const noexcept {
    *y_rate += lp_a1_ * (x - *y) - lp_a2_ * *y_rate;
    *y += dt_s_ * *y_rate;
  }

  void integrate_gyro(const Vec3<S>& gyr_rad_s) noexcept {
    State<S>& s = state_;
    const S g2 = gyr_rad_s.squaredNorm();
    s.motion_gyr2 += a_rest_ * (g2 - s.motion_gyr2);
    if (!s.started) {
      s.started = true;
      return;  // the first sample's instant is where the orientation starts
    }
    const Vec3<S> w = gyr_rad_s - s.bias_rad_s;
    const S angle = w.norm() * dt_s_;
    if (angle > S(0)) {
      const S h = angle / S(2);
      const Vec3<S> axis = w.normalized() * std::sin(h);
      const Quat<S> dq(std::cos(h), axis.x(), axis.y(), axis.z());
      state_.q_is = (state_.q_is * dq).normalized();
    }
  }

  void correct_inclination(const Vec3<S>& acc_mps2) noexcept {
    if (!(acc_mps2.squaredNorm() > S(1e-6))) {
      return;  // free fall or a dead sensor: nothing to learn about gravity
    }
    State<S>& s = state_;
    const Mat3<S> r_is = s.q_is.toRotationMatrix();
    const Vec3<S> acc_i = r_is * acc_mps2;
    if (s.acc_count > 0) {
      const S dev = acc_mps2.norm() - s.acc_i_lp.norm();
      s.motion_acc_dev2 += a_rest_ * (dev * dev - s.motion_acc_dev2);
    }
    const Vec3<S> rb_i = r_is * s.bias_rad_s;
    s.acc_count = saturating_increment(s.acc_count);
    if (s.acc_count <= startup_samples_) {
      // Start-up: the plain mean of everything seen so far. Started in motion, the first sample may be far from
      // gravity; the mean forgets it as 1/n, the low-pass only as exp(-t/tau) after a long transient.
      const S a = S(1) / static_cast<S>(s.acc_count);
      s.acc_i_lp += a * (acc_i - s.acc_i_lp);
      s.r_is_lp += a * (r_is - s.r_is_lp);
      s.rb_i_lp += a * (rb_i - s.rb_i_lp);
    } else {
      lowpass2(&s.acc_i_lp, &s.acc_i_lp_rate, acc_i);
      lowpass2(&s.r_is_lp, &s.r_is_lp_rate, r_is);
      lowpass2(&s.rb_i_lp, &s.rb_i_lp_rate, rb_i);
    }

    // Rotate the filtered gravity onto +z with the shortest (horizontal-axis) rotation.
    const Vec3<S> g_e = (s.q_ei * s.acc_i_lp).normalized();
    const S c = g_e.z();
    const Vec3<S> axis_sin(g_e.y(), -g_e.x(), S(0));  // g_e x e_z, |.| = sin(angle)
    const S sin_a = axis_sin.norm();
    Vec3<S> corr_rad = Vec3<S>::Zero();
    if (sin_a > S(1e-9)) {
      const S angle = std::atan2(sin_a, c);
      corr_rad = axis_sin * (angle / sin_a);
      const S h = angle / S(2);
      const Vec3<S> v = axis_sin * (std::sin(h) / sin_a);
      s.q_ei = (Quat<S>(std::cos(h), v.x(), v.y(), v.z()) * s.q_ei).normalized();
    } else if (c < S(0)) {
      s.q_ei = (Quat<S>(S(0), S(1), S(0), S(0)) * s.q_ei).normalized();  // upside down: any horizontal axis
    }

    // During start-up the correction rate is the mean settling, not gyro drift: no motion bias update then.
    const Mat3<S> r_ei = s.q_ei.toRotationMatrix();
    if (params_.motion_bias_estimation && !s.rest && s.acc_count > startup_samples_) {
      update_bias_motion(r_ei, corr_rad / dt_s_);
    }
    grow_bias_covariance(r_ei.row(2) * r_is);
  }

  // The correction rate c (frame E) undoes the drift the bias error causes: c = -R_EI R_IS (b - b_hat),
  // horizontal rows only. Both sides seen through the acc filter, so z = LP(R b_hat) - c = LP(R) b.
  void update_bias_motion(const Mat3<S>& r_ei, const Vec3<S>& corr_rate_e) noexcept {
    State<S>& s = state_;
    const Eigen::Matrix<S, 2, 3> h = (r_ei * s.r_is_lp).template topRows<2>();
    const Eigen::Matrix<S, 2, 1> z = (r_ei * s.rb_i_lp - corr_rate_e).template head<2>();
    const Eigen::Matrix<S, 3, 2> ph = s.bias_p * h.transpose();
    Eigen::Matrix<S, 2, 2> sm = h * ph;
    const S r =
        r_motion_ * (S(1) + s.motion_acc_dev2 * inv_motion_acc_th2_) * (S(1) + s.motion_gyr2 * inv_motion_gyr_th2_);
    sm(0, 0) += r;
    sm(1, 1) += r;
    const S det = sm(0, 0) * sm(1, 1) - sm(0, 1) * sm(1, 0);
    if (!(det > S(0))) {
      return;
    }
    Eigen::Matrix<S, 2, 2> sinv;
    sinv << sm(1, 1), -sm(0, 1), -sm(1, 0), sm(0, 0);
    sinv /= det;
    const Eigen::Matrix<S, 3, 2> k = ph * sinv;
    s.bias_rad_s += k * (z - h * s.bias_rad_s);
    s.bias_p -= k * ph.transpose();
    finish_bias_update();
  }

  void update_bias_rest() noexcept {
    State<S>& s = state_;
    Mat3<S> sm = s.bias_p;
    // A block mean of n samples is as noisy as one sample over n, plus the floor r_rest (what stays correlated).
    sm.diagonal().array() += r_rest_ + s.rest_gyr_dev2 / (S(3) * static_cast<S>(s.rest_count));
    const Mat3<S> k = s.bias_p * sm.inverse();
    s.bias_rad_s += k * (s.rest_gyr_mean - s.bias_rad_s);
    s.bias_p -= k * s.bias_p;
    finish_bias_update();
  }

  void finish_bias_update() noexcept {
    State<S>& s = state_;
    s.bias_p = (s.bias_p + s.bias_p.transpose()) * S(0.5);
    for (int i = 0; i < 3; ++i) {
      s.bias_rad_s(i) = std::fmin(std::fmax(s.bias_rad_s(i), -bias_clip_rad_s_), bias_clip_rad_s_);
    }
  }

  // Process noise in frame E: full growth about the horizontal axes, a small fraction about the vertical, which
  // no update observes in motion (it would otherwise grow until a rest phase, and pull noise into the bias).
  // With u the vertical in sensor coordinates, R_SE diag(q, q, f q) R_ES = q I - (1 - f) q u u^T.
  void grow_bias_covariance(const Eigen::Matrix<S, 1, 3>& up_in_sensor) noexcept {
    State<S>& s = state_;
    s.bias_p.diagonal().array() += q_bias_;
    if (!s.rest) {
      s.bias_p -= (q_bias_ * (S(1) - params_.bias_vertical_forgetting)) * (up_in_sensor.transpose() * up_in_sensor);
    }
    for (int i = 0; i < 3; ++i) {
      const S pii = s.bias_p(i, i);
      if (pii > p_init_) {
        const S f = std::sqrt(p_init_ / pii);
        s.bias_p.row(i) *= f;
        s.bias_p.col(i) *= f;
      }
    }
  }

  void update_rest(const Vec3<S>& gyr_rad_s, const Vec3<S>& acc_mps2) noexcept {
    State<S>& s = state_;
    if (!s.rest_init) {
      s.rest_gyr_lp = gyr_rad_s;
      s.rest_acc_lp = acc_mps2;
      s.rest_init = true;
    }
    s.rest_gyr_lp += a_rest_ * (gyr_rad_s - s.rest_gyr_lp);
    s.rest_acc_lp += a_rest_ * (acc_mps2 - s.rest_acc_lp);
    s.rest_gyr_dev2 += a_rest_ * ((gyr_rad_s - s.rest_gyr_lp).squaredNorm() - s.rest_gyr_dev2);
    s.rest_acc_dev2 += a_rest_ * ((acc_mps2 - s.rest_acc_lp).squaredNorm() - s.rest_acc_dev2);
    const bool still = s.rest_gyr_dev2 < rest_th_gyr2_ && s.rest_acc_dev2 < rest_th_acc2_ &&
                       s.rest_gyr_lp.squaredNorm() < rest_th_gyr2_;
    if (still) {
      s.rest_time_s += dt_s_;
      s.rest = s.rest_time_s >= params_.rest_min_time_s;
    } else {
      s.rest_time_s = S(0);
      s.rest = false;
      s.rest_count = 0;
    }
    if (s.rest) {
      // The low-pass still remembers the motion before the block; the block's own running mean does not.
      s.rest_count = saturating_increment(s.rest_count);
      s.rest_gyr_mean += (gyr_rad_s - s.rest_gyr_mean) / static_cast<S>(s.rest_count);
      if (params_.rest_bias_estimation) {
        update_bias_rest();
      }
    }
  }

  void correct_heading(const Vec3<S>& gyr_rad_s, const Vec3<S>& mag_ut) noexcept {
    State<S>& s = state_;
    const S norm = mag_ut.norm();
    if (!(norm > S(1e-6))) {
      return;
    }
    const Vec3<S> m_e = s.q_ei * (s.q_is * mag_ut);
    const S dip = std::asin(std::fmin(std::fmax(m_e.z() / norm, S(-1)), S(1)));

    S k = k_mag_;
    if (!valid()) {
      // Tilt not settled yet: heading follows the field, but a reference norm and dip taken now could be far off
      // (a start in motion), and the mean restarts once the tilt is valid.
      s.mag_tilt_settled = false;
    } else {
      if (!s.mag_tilt_settled) {
        s.mag_tilt_settled = true;
        s.mag_count = 0;
      }
      if (params_.mag_disturbance_rejection) {
        k = disturbance_gain(gyr_rad_s, norm, dip);
      }
    }
    if (k > S(0)) {
      s.mag_count = saturating_increment(s.mag_count);
      k = startup_gain(k, s.mag_count);
      const S target = std::atan2(m_e.x(), m_e.y());
      s.heading_rad = wrap(s.heading_rad + k * wrap(target - s.heading_rad));
    }
  }

  /// Gain for this field sample: k_mag when the field matches the reference, zero (or reduced after a long
  /// disturbance) when it does not. Also maintains the reference and the candidate for a new one.
  [[nodiscard]] S disturbance_gain(const Vec3<S>& gyr_rad_s, S norm, S dip) noexcept {
    State<S>& s = state_;
    if (!s.mag_ref_valid) {
      s.mag_norm_lp_ut = norm;
      s.mag_dip_lp_rad = dip;
      s.mag_ref_norm_ut = norm;
      s.mag_ref_dip_rad = dip;
      s.mag_cand_norm_ut = norm;
      s.mag_cand_dip_rad = dip;
      s.mag_ref_valid = true;
      s.mag_undisturbed_s = params_.mag_min_undisturbed_s;
    }
    s.mag_norm_lp_ut += a_mag_lp_ * (norm - s.mag_norm_lp_ut);
    s.mag_dip_lp_rad += a_mag_lp_ * (dip - s.mag_dip_lp_rad);
    const S n = s.mag_norm_lp_ut;
    const S d = s.mag_dip_lp_rad;

    const bool matches_ref = std::fabs(n - s.mag_ref_norm_ut) < params_.mag_norm_th * s.mag_ref_norm_ut &&
                             std::fabs(d - s.mag_ref_dip_rad) < mag_dip_th_rad_;
    if (matches_ref) {
      s.mag_undisturbed_s += dt_s_;
      if (s.mag_undisturbed_s >= params_.mag_min_undisturbed_s) {
        s.mag_disturbed = false;
        s.mag_ref_norm_ut += a_mag_ref_ * (n - s.mag_ref_norm_ut);
        s.mag_ref_dip_rad += a_mag_ref_ * (d - s.mag_ref_dip_rad);
      }
    } else {
      s.mag_undisturbed_s = S(0);
      s.mag_disturbed = true;
    }

    // A field that stays self-consistent while the sensor turns is the new environment, not a passing magnet.
    const bool matches_cand = std::fabs(n - s.mag_cand_norm_ut) < params_.mag_norm_th * s.mag_cand_norm_ut &&
                              std::fabs(d - s.mag_cand_dip_rad) < mag_dip_th_rad_;
    if (matches_cand) {
      if ((gyr_rad_s - s.bias_rad_s).norm() >= mag_new_min_gyr_rad_s_) {
        s.mag_cand_time_s += dt_s_;
        const S a = dt_s_ / (s.mag_cand_time_s + dt_s_);
        s.mag_cand_norm_ut += a * (n - s.mag_cand_norm_ut);
        s.mag_cand_dip_rad += a * (d - s.mag_cand_dip_rad);
      }
    } else {
      s.mag_cand_norm_ut = n;
      s.mag_cand_dip_rad = d;
      s.mag_cand_time_s = S(0);
    }
    const S accept_after_s = s.mag_new_accepted ? params_.mag_new_time_s : params_.mag_new_first_time_s;
    if (s.mag_disturbed && s.mag_cand_time_s >= accept_after_s) {
      s.mag_ref_norm_ut = s.mag_cand_norm_ut;
      s.mag_ref_dip_rad = s.mag_cand_dip_rad;
      s.mag_disturbed = false;
      s.mag_undisturbed_s = params_.mag_min_undisturbed_s;
      s.mag_new_accepted = true;
      s.mag_rejection_s = S(0);
    }

    if (!s.mag_disturbed) {
      s.mag_rejection_s = std::fmax(s.mag_rejection_s - params_.mag_rejection_factor * dt_s_, S(0));
      return k_mag_;
    }
    s.mag_rejection_s += dt_s_;
    if (s.mag_rejection_s > params_.mag_max_rejection_s) {
      return k_mag_ / params_.mag_rejection_factor;
    }
    return S(0);
  }

  Params<S> params_{};
  State<S> state_{};
  S dt_s_ = S(0);
  // Per-sample constants derived from params and the period in make(), so update() needs no exp().
  std::uint32_t startup_samples_ = 0;
  S lp_a1_ = S(0);
  S lp_a2_ = S(0);
  S k_mag_ = S(0);
  S a_rest_ = S(0);
  S a_mag_lp_ = S(0);
  S a_mag_ref_ = S(0);
  S p_init_ = S(0);
  S q_bias_ = S(0);
  S r_motion_ = S(0);
  S r_rest_ = S(0);
  S bias_clip_rad_s_ = S(0);
  S rest_th_gyr2_ = S(0);
  S rest_th_acc2_ = S(0);
  S mag_dip_th_rad_ = S(0);
  S mag_new_min_gyr_rad_s_ = S(0);
  S inv_motion_acc_th2_ = S(0);
  S inv_motion_gyr_th2_ = S(0);
};

}  // namespace legcal::fusion
