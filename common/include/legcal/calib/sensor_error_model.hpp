// The relative-orientation model (13) with the sensor errors that limit it on a real suit: a constant bias per
// accelerometer and, per joint, a slowly varying error of the relative orientation between its two IMUs.
//
// Why these two: (13) compares the joint centre's specific force seen from two IMUs in the global frame. An
// orientation error of angle d rotates the whole specific force (gravity included), so 1 degree of relative tilt
// is 0.17 m/s^2 of residual, as large as the lever-arm signal of a slow movement; a heading offset (magnetic
// disturbance, a 6D filter) rotates the horizontal acceleration. Fusion filters drift slowly, so each joint's
// error is modelled as a rotation vector that is a linear spline over the window with K knots. An accelerometer
// bias of a few mg, seen through K (about 10 s^-2 in walking), is a few mm of lever arm; as the IMU turns, its
// bias turns with it in G, which separates it from the lever arms and from the rotation error.
//
// Everything is written in the global frame G: e = (I + [d(t)]x) R_GP (a_P - b_P - K_P l_P) - R_GD (a_D - b_D - K_D
// l_D) with (P, D) = (A, B) for the hip and (C, B) for the knee; at d = 0, b = 0 it is R_GP times the paper's (13). Not
// every bias direction is observable: with hip and knee flexing about nearly parallel axes, a bias along that axis on
// A, B and C together is close to a null direction, and the bias of a segment that barely turns (the pelvis) trades
// against a tilt error. The priors keep those directions bounded; their effect on the lever arms is absorbed either
// way, and the lever arms' covariance is the marginal one (marginal_information below). The first-order rotation (I +
// [d]x) is exact enough: at 3 degrees its error is 0.14 % of the specific force.
#pragma once

#include <array>

#include "legcal/frame_view.hpp"
#include "legcal/kinematics/kinematics.hpp"
#include "legcal/util/span.hpp"

namespace legcal::calib {

/// Parameter layout: [l_mA l_mB l_nB l_nC | b_A b_B b_C | hip knots (3 each) | knee knots (3 each)].
template <int K>
struct SensorErrorLayout {
  static_assert(K >= 2, "a linear spline needs two knots");
  static constexpr int kLever = 0;
  static constexpr int kBias = 12;
  static constexpr int kRotHip = 21;
  static constexpr int kRotKnee = 21 + 3 * K;
  static constexpr int kN = 21 + 6 * K;
};

/// Knots of the rotation-error spline in the default build: one every 10-15 s of a 40-60 s window.
inline constexpr int kDefaultRotationKnots = 5;

template <typename S>
struct SensorErrorConfig {
  bool estimate_bias = true;
  bool estimate_rotation = true;
  /// Priors (1 sigma) that keep weakly excited parameters well posed, e.g. a knot in a phase without motion.
  S bias_prior_mps2 = S(0.3);
  S rotation_prior_rad = S(0.1);
  /// Data residual sigma: puts the priors in the units of the data residuals.
  S data_sigma_mps2 = S(0.05);
  /// Pins the knee's along-axis component (hinge convention, models/hinge.hpp) when > 0.
  S hinge_prior_weight = S(0);
  Vec3<S> knee_axis_b = Vec3<S>::Zero();
  Vec3<S> knee_axis_c = Vec3<S>::Zero();
};

template <typename S, int K = kDefaultRotationKnots>
class SensorErrorProblem {
 public:
  using Layout = SensorErrorLayout<K>;
  static constexpr int N = Layout::kN;

  SensorErrorProblem(FrameView<S> frames, const SensorErrorConfig<S>& config) noexcept
      : frames_(frames), config_(config) {}

  /// Spline weights of frame i: knot k0 gets w0, knot k0 + 1 gets 1 - w0.
  static void knot_weights(std::size_t i, std::size_t n, int* k0, S* w0) noexcept {
    const S u = n > 1 ? S(K - 1) * static_cast<S>(i) / static_cast<S>(n - 1) : S(0);
    int k = static_cast<int>(u);
    k = k > K - 2 ? K - 2 : k;
    *k0 = k;
    *w0 = S(1) - (u - static_cast<S>(k));
  }

  template <class Sink>
  void evaluate(const VecN<S, N>& x, Sink& sink) const noexcept {
    const std::size_t n = frames_.size();
    for (std::size_t i = 0; i < n; ++i) {
      const KinFrame<S>& f = frames_[i];
      int k0 = 0;
      S w0 = S(1);
      knot_weights(i, n, &k0, &w0);
      const Mat3<S> r_ga = f[ImuId::kA].q_gs.toRotationMatrix();
      const Mat3<S> r_gb = f[ImuId::kB].q_gs.toRotationMatrix();
      const Mat3<S> r_gc = f[ImuId::kC].q_gs.toRotationMatrix();
      joint(f[ImuId::kA], r_ga, f[ImuId::kB], r_gb, x, Layout::kLever + 0, Layout::kLever + 3, Layout::kBias + 0,
            Layout::kBias + 3, Layout::kRotHip, k0, w0, sink);
      joint(f[ImuId::kC], r_gc, f[ImuId::kB], r_gb, x, Layout::kLever + 9, Layout::kLever + 6, Layout::kBias + 6,
            Layout::kBias + 3, Layout::kRotKnee, k0, w0, sink);
    }
    priors(x, sink);
  }

 private:
  /// One joint's residual: proximal/own IMU P (A or C) against the shared thigh IMU D = B.
  template <class Sink>
  void joint(const ImuKin<S>& p, const Mat3<S>& r_gp, const ImuKin<S>& d, const Mat3<S>& r_gd, const VecN<S, N>& x,
             int l_p, int l_d, int b_p, int b_d, int rot, int k0, S w0, Sink& sink) const noexcept {
    const Vec3<S> delta =
        w0 * x.template segment<3>(rot + 3 * k0) + (S(1) - w0) * x.template segment<3>(rot + 3 * k0 + 3);
    const Mat3<S> kp = kinematics::k_matrix(p);
    const Mat3<S> kd = kinematics::k_matrix(d);
    const Vec3<S> u_p = r_gp * (p.acc_mps2 - x.template segment<3>(b_p) - kp * x.template segment<3>(l_p));
    const Vec3<S> u_d = r_gd * (d.acc_mps2 - x.template segment<3>(b_d) - kd * x.template segment<3>(l_d));
    const Vec3<S> e = u_p + delta.cross(u_p) - u_d;
    if (!sink.wants_jacobian()) {
      sink.add(e);
      return;
    }
    // Only 18 of the N columns are nonzero: own and shared lever arm, their biases, the two active knots.
    const int knot = rot + 3 * k0;
    const std::array<int, 18> cols = {l_p, l_p + 1, l_p + 2, l_d,  l_d + 1,  l_d + 2,  b_p,      b_p + 1,  b_p + 2,
                                      b_d, b_d + 1, b_d + 2, knot, knot + 1, knot + 2, knot + 3, knot + 4, knot + 5};
    Eigen::Matrix<S, 3, 18> j = Eigen::Matrix<S, 3, 18>::Zero();
    const Mat3<S> rot_p = (Mat3<S>::Identity() + kinematics::skew(delta)) * r_gp;
    j.template block<3, 3>(0, 0) = -rot_p * kp;
    j.template block<3, 3>(0, 3) = r_gd * kd;
    if (config_.estimate_bias) {
      j.template block<3, 3>(0, 6) = -rot_p;
      j.template block<3, 3>(0, 9) = r_gd;
    }
    if (config_.estimate_rotation) {
      const Mat3<S> de_ddelta = -kinematics::skew(u_p);
      j.template block<3, 3>(0, 12) = w0 * de_ddelta;
      j.template block<3, 3>(0, 15) = (S(1) - w0) * de_ddelta;
    }
    sink.add_sparse(e, j, cols);
  }

  template <class Sink>
  void priors(const VecN<S, N>& x, Sink& sink) const noexcept {
    // A parameter that is not estimated gets a zero Jacobian from the data and a prior at zero: it stays at its
    // start value (zero) and is marginalised without effect.
    const S w_bias = config_.data_sigma_mps2 / config_.bias_prior_mps2;
    const S w_rot = config_.data_sigma_mps2 / config_.rotation_prior_rad;
    Eigen::Matrix<S, 1, N> jp;
    for (int q = Layout::kBias; q < N; ++q) {
      const S w = q < Layout::kRotHip ? w_bias : w_rot;
      jp.setZero();
      jp(q) = w;
      if (sink.wants_jacobian()) {
        sink.add_exact(VecN<S, 1>(w * x(q)), jp);
      } else {
        sink.add_exact(VecN<S, 1>(w * x(q)));
      }
    }
    if (config_.hinge_prior_weight > S(0)) {
      Eigen::Matrix<S, 1, N> jh = Eigen::Matrix<S, 1, N>::Zero();
      jh.template segment<3>(6) = config_.hinge_prior_weight * config_.knee_axis_b.transpose();
      jh.template segment<3>(9) = config_.hinge_prior_weight * config_.knee_axis_c.transpose();
      const VecN<S, 1> e(jh.dot(x));
      if (sink.wants_jacobian()) {
        sink.add_exact(e, jh);
      } else {
        sink.add_exact(e);
      }
    }
  }

  FrameView<S> frames_;
  SensorErrorConfig<S> config_;
};

/// Fisher information of the first M parameters with the others marginalised out (Schur complement): the
/// lever arms' information once the nuisance parameters have taken what they explain. Column by column, so that
/// its stack is one R x R factor and a few R-vectors (on the hub, N = 51: 6 KB rather than 18).
template <typename S, int M, int N>
[[nodiscard]] MatN<S, M> marginal_information(const MatN<S, N>& h) noexcept {
  constexpr int R = N - M;
  MatN<S, M> out = h.template topLeftCorner<M, M>();
  MatN<S, R> hnn = h.template bottomRightCorner<R, R>();
  const Eigen::LDLT<Eigen::Ref<MatN<S, R>>> ldlt(hnn);  // in place: one R x R matrix of stack, not two
  if (ldlt.info() != Eigen::Success) {
    return out;
  }
  for (int c = 0; c < M; ++c) {
    const VecN<S, R> v = ldlt.solve(VecN<S, R>(h.template block<1, R>(c, M).transpose()));
    for (int a = 0; a < M; ++a) {
      out(a, c) -= h.template block<1, R>(a, M).dot(v.transpose());
    }
  }
  return out;
}

}  // namespace legcal::calib
