// The gate: per joint, whether a calibration's lever arms can be trusted to the stated accuracy.
//
// Verdicts, most severe first (a joint gets the first that applies):
//   implausible        anatomically impossible: a thigh (hip centre to knee centre, |l_mB - l_nB|) outside
//                      [thigh_min_m, thigh_max_m] (both joints), or a lever arm longer than max_lever_m
//   inconsistent       the data contradict the model: the solver failed, an IMU's orientations disagree with its
//                      gyro, or the first and second half of the window disagree beyond their sigma (a strap that
//                      slipped, an orientation that drifted, a model that does not hold)
//   needs_more_motion  consistent but not accurate enough: the joint's worst 2-sigma (largest eigenvalue of its
//                      6 x 6 block of the reported covariance) exceeds max_2sigma_m, or the window was too short
//                      for an uncertainty at all; with the movement to add
//   ok                 none of the above: the joint's lever arms are within max_2sigma_m (2 sigma, worst direction;
//                      for a hinge knee, the worst direction across its axis: the along-axis part is unobservable)
// The reported covariance is calib/uncertainty.hpp's; the live excitation meter reads the same sigma.
#pragma once

#include <cmath>
#include <cstdint>

#include <Eigen/Eigenvalues>

#include "legcal/calib/calibrate.hpp"
#include "legcal/calib/heading.hpp"
#include "legcal/frame_view.hpp"
#include "legcal/kinematics/kinematics.hpp"
#include "legcal/models/hinge.hpp"

namespace legcal::calib {

enum class Verdict : std::uint8_t { kOk, kNeedsMoreMotion, kInconsistent, kImplausible };

[[nodiscard]] constexpr const char* to_string(Verdict v) noexcept {
  switch (v) {
    case Verdict::kOk: return "ok";
    case Verdict::kNeedsMoreMotion: return "needs_more_motion";
    case Verdict::kInconsistent: return "inconsistent";
    case Verdict::kImplausible: return "implausible";
  }
  return "unknown";
}

enum class GateReason : std::uint8_t {
  kNone,
  kNotSolved,                ///< the calibration's status is not ok (solver, input, axes); see the status
  kNoUncertainty,            ///< too few time blocks for the score scatter: the window is too short
  kSigmaAboveTarget,         ///< worst 2-sigma above max_2sigma_m
  kHalvesDisagree,           ///< first and second half of the window disagree beyond their sigma
  kOrientationGyroMismatch,  ///< an IMU's orientation does not turn as its gyro says
  kThighLength,              ///< |l_mB - l_nB| outside the anatomical range
  kLeverArmTooLong,          ///< a lever arm over max_lever_m
};

[[nodiscard]] constexpr const char* to_string(GateReason r) noexcept {
  switch (r) {
    case GateReason::kNone: return "none";
    case GateReason::kNotSolved: return "not_solved";
    case GateReason::kNoUncertainty: return "window_too_short";
    case GateReason::kSigmaAboveTarget: return "sigma_above_target";
    case GateReason::kHalvesDisagree: return "halves_disagree";
    case GateReason::kOrientationGyroMismatch: return "orientation_gyro_mismatch";
    case GateReason::kThighLength: return "thigh_length";
    case GateReason::kLeverArmTooLong: return "lever_arm_too_long";
  }
  return "unknown";
}

/// The movement that would help a joint that needs more motion.
enum class MotionHint : std::uint8_t {
  kNone,
  kMoveJoint,   ///< the joint barely moved: flex and extend it
  kSecondAxis,  ///< it moved about one axis only: add rotation about another (swing the leg sideways, turn)
  kPelvis,      ///< the pelvis side is the weak one: walk, turn, move the pelvis
  kLonger,      ///< everything moves: keep moving for longer
};

[[nodiscard]] constexpr const char* to_string(MotionHint h) noexcept {
  switch (h) {
    case MotionHint::kNone: return "";
    case MotionHint::kMoveJoint: return "flex and extend the joint";
    case MotionHint::kSecondAxis: return "add rotation about a second axis (swing the leg sideways, turn on the spot)";
    case MotionHint::kPelvis: return "move the pelvis (walk with turns, rotate the hips)";
    case MotionHint::kLonger: return "keep moving for longer";
  }
  return "";
}

template <typename S>
struct GateOptions {
  S max_2sigma_m = S(0.01);          ///< ok only if the joint's worst 2-sigma is at most this
  S halves_z_max = S(3.5);            ///< inconsistent above: |half difference| / its sigma, worst component
  S halves_floor_m = S(0.002);       ///< added in quadrature to the halves' sigma (keeps exact data from tripping it)
  /// inconsistent above: the orientations' turn over 1 s blocks against the gyros' (check_orientation_against_gyro)
  S orientation_gyro_max = S(0.25);
  S thigh_min_m = S(0.25);
  S thigh_max_m = S(0.60);
  S max_lever_m = S(0.40);
  S still_rate_rad_s = S(0.3);  ///< a joint's relative rate below this (rms): it barely moved
  S one_axis_spread = S(0.05);  ///< second/first eigenvalue of the relative rate's scatter below this: one axis
};

template <typename S>
struct JointGate {
  Verdict verdict = Verdict::kNeedsMoreMotion;
  GateReason reason = GateReason::kNotSolved;
  MotionHint hint = MotionHint::kNone;
  S accuracy_2sigma_m = std::numeric_limits<S>::infinity();  ///< worst-direction 2-sigma of the joint
  S halves_z = S(0);
  S orientation_gyro_mismatch = S(0);  ///< worse of the joint's two IMUs
  S rate_rms_rad_s = S(0);             ///< the joint's relative angular rate
  S axis_spread = S(0);
  [[nodiscard]] bool ok() const noexcept { return verdict == Verdict::kOk; }
};

template <typename S>
struct GateResult {
  JointGate<S> hip;
  JointGate<S> knee;
  S thigh_length_m = S(0);
  [[nodiscard]] bool ok() const noexcept { return hip.ok() && knee.ok(); }
};

namespace detail {

/// RMS and second/first eigenvalue ratio of a joint's relative angular rate (proximal IMU's frame).
template <typename S>
void relative_rate(FrameView<S> frames, ImuId p, S* rms, S* spread) noexcept {
  Mat3<S> scatter = Mat3<S>::Zero();
  for (const KinFrame<S>& f : frames) {
    const Mat3<S> r_pb = kinematics::relative_rotation(f[p].q_gs, f[ImuId::kB].q_gs);
    const Vec3<S> w = f[p].gyr_rad_s - r_pb * f[ImuId::kB].gyr_rad_s;
    scatter.noalias() += w * w.transpose();
  }
  const S n = S(frames.size() > 0 ? frames.size() : 1);
  *rms = std::sqrt(scatter.trace() / n);
  const Eigen::SelfAdjointEigenSolver<Mat3<S>> es(scatter, Eigen::EigenvaluesOnly);
  *spread = es.eigenvalues()(2) > S(0) ? es.eigenvalues()(1) / es.eigenvalues()(2) : S(0);
}

template <typename S>
void judge_joint(const CalibResult<S>& r, int first, const S mismatch, const GateOptions<S>& o,
                 JointGate<S>* g) noexcept {
  g->orientation_gyro_mismatch = mismatch;
  // Accuracy: worst direction of the joint's block. A hinge knee's along-axis direction is left out: no motion
  // of a hinge observes it, the kinematic chain does not depend on it (both lever arms shift along the same axis),
  // and the result reports it apart (knee_along_axis_sigma_m); what ok promises is the observable part.
  MatN<S, 6> block = r.covariance_m2.template block<6, 6>(first, first);
  if (first == 6 && r.knee_is_hinge && r.knee_axis_b.squaredNorm() > S(0) && r.knee_axis_c.squaredNorm() > S(0)) {
    const VecN<S, 6> d = models::hinge_null_direction(r.knee_axis_b, r.knee_axis_c).template tail<6>();
    const MatN<S, 6> p = MatN<S, 6>::Identity() - d * d.transpose();
    block = p * block * p;
  }
  bool finite = r.uncertainty_ok && block.allFinite();
  for (int i = first; i < first + 6; ++i) {
    const S s = r.std_m.stacked()(i);
    finite = finite && std::isfinite(s);
  }
  VecN<S, 6> weakest = VecN<S, 6>::Zero();
  if (finite) {
    const Eigen::SelfAdjointEigenSolver<MatN<S, 6>> es(block);
    g->accuracy_2sigma_m = S(2) * std::sqrt(std::max(es.eigenvalues()(5), S(0)));
    weakest = es.eigenvectors().col(5);
  }
  // Consistency of the halves.
  S z = S(0);
  for (int i = first; i < first + 6; ++i) {
    const S v = r.halves_covariance_m2(i, i) + o.halves_floor_m * o.halves_floor_m;
    z = std::max(z, std::fabs(r.halves_difference_m(i)) / std::sqrt(v));
  }
  g->halves_z = z;

  g->hint = MotionHint::kNone;
  if (r.status != CalibStatus::kOk && r.status != CalibStatus::kInsufficientExcitation) {
    const bool more_motion = r.status == CalibStatus::kAxisEstimationFailed || r.status == CalibStatus::kTooFewSamples;
    g->verdict = more_motion ? Verdict::kNeedsMoreMotion : Verdict::kInconsistent;
    g->reason = GateReason::kNotSolved;
  } else if (mismatch > o.orientation_gyro_max) {
    g->verdict = Verdict::kInconsistent;
    g->reason = GateReason::kOrientationGyroMismatch;
  } else if (!finite) {
    g->verdict = Verdict::kNeedsMoreMotion;
    g->reason = GateReason::kNoUncertainty;
    g->hint = MotionHint::kLonger;
  } else if (z > o.halves_z_max) {
    g->verdict = Verdict::kInconsistent;
    g->reason = GateReason::kHalvesDisagree;
  } else if (!(g->accuracy_2sigma_m <= o.max_2sigma_m)) {
    g->verdict = Verdict::kNeedsMoreMotion;
    g->reason = GateReason::kSigmaAboveTarget;
  } else {
    g->verdict = Verdict::kOk;
    g->reason = GateReason::kNone;
  }
  if (g->verdict == Verdict::kNeedsMoreMotion && g->hint == MotionHint::kNone) {
    if (g->rate_rms_rad_s < o.still_rate_rad_s) {
      g->hint = MotionHint::kMoveJoint;
    } else if (first == 0 && weakest.template head<3>().squaredNorm() > S(0.5)) {
      g->hint = MotionHint::kPelvis;  // the hip's weakest direction lies mostly in l_mA
    } else if (g->axis_spread < o.one_axis_spread) {
      g->hint = MotionHint::kSecondAxis;
    } else {
      g->hint = MotionHint::kLonger;
    }
  }
}

}  // namespace detail

/// Judges a calibration over the same preprocessed frames it ran on. Without orientations the orientation check
/// and the rate statistics are skipped.
template <typename S>
[[nodiscard]] GateResult<S> evaluate_gate(FrameView<S> frames, S rate_hz, bool has_orientation, const CalibResult<S>& r,
                                          const GateOptions<S>& o) noexcept {
  GateResult<S> g;
  S mismatch[3] = {S(0), S(0), S(0)};
  if (has_orientation && frames.size() > 1) {
    // The check calibrate() makes before it trusts the orientations (calib/heading.hpp), held to a stricter bound:
    // over 1 s blocks, so a filter's correction jitter between samples does not count, a wandering heading does.
    const OrientationGyroCheck<S> check = check_orientation_against_gyro(frames, rate_hz);
    if (check.checked) {
      for (std::size_t s = 0; s < 3; ++s) {
        mismatch[s] = check.mismatch[s];
      }
    }
    detail::relative_rate(frames, ImuId::kA, &g.hip.rate_rms_rad_s, &g.hip.axis_spread);
    detail::relative_rate(frames, ImuId::kC, &g.knee.rate_rms_rad_s, &g.knee.axis_spread);
  } else {
    // Seel's methods need no orientation: the rates come from the gyro norms' scatter instead (frame-free).
    g.hip.rate_rms_rad_s = g.knee.rate_rms_rad_s = o.still_rate_rad_s;
    g.hip.axis_spread = g.knee.axis_spread = o.one_axis_spread;
  }
  detail::judge_joint(r, 0, std::max(mismatch[0], mismatch[1]), o, &g.hip);
  detail::judge_joint(r, 6, std::max(mismatch[2], mismatch[1]), o, &g.knee);
  // Anatomy, the most severe verdict, last so it overrides.
  g.thigh_length_m = (r.lever.l_mb_m - r.lever.l_nb_m).norm();
  if (r.status == CalibStatus::kOk || r.status == CalibStatus::kInsufficientExcitation) {
    const bool thigh_bad = !(g.thigh_length_m >= o.thigh_min_m && g.thigh_length_m <= o.thigh_max_m);
    const bool hip_long = !(r.lever.l_ma_m.norm() <= o.max_lever_m && r.lever.l_mb_m.norm() <= o.max_lever_m);
    const bool knee_long = !(r.lever.l_nb_m.norm() <= o.max_lever_m && r.lever.l_nc_m.norm() <= o.max_lever_m);
    JointGate<S>* joints[2] = {&g.hip, &g.knee};
    const bool too_long[2] = {hip_long, knee_long};
    for (int k = 0; k < 2; ++k) {
      if (too_long[k]) {
        joints[k]->verdict = Verdict::kImplausible;
        joints[k]->reason = GateReason::kLeverArmTooLong;
        joints[k]->hint = MotionHint::kNone;
      } else if (thigh_bad) {
        joints[k]->verdict = Verdict::kImplausible;
        joints[k]->reason = GateReason::kThighLength;
        joints[k]->hint = MotionHint::kNone;
      }
    }
  }
  return g;
}

}  // namespace legcal::calib
